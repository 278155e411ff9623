#!/usr/bin/env bash
# Byte-for-byte comparison of the default session's outputs between two revisions: builds
# `tendon-bench` at BASE (default HEAD) in a temporary worktree and in the working tree (the dev
# profile the tests use, so the dependencies are already built), runs
# `tendon-bench run --default-scale quick` with each into target/compare/{base,head}, and
# compares every CSV, TOML, YAML, JSON, SVG, PNG, JPEG and report.md they wrote (report.md with
# its output folder and stage times masked). The files that record the run itself (stage.json,
# run.json, session.json: times, paths, the tool's version) and report.html (it embeds them) are
# listed as "not compared". Exit status 0 when every compared file is identical, 1 otherwise.
#
# usage: scripts/compare_outputs.sh [BASE] [-- extra `run` arguments]
#   scripts/compare_outputs.sh            # working tree against HEAD
#   scripts/compare_outputs.sh a465f3a    # working tree against a revision
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
base=HEAD
if [[ $# -gt 0 && $1 != -- ]]; then base=$1; shift; fi
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
./scripts/setup.sh
work="$root/target/compare"
rm -rf "$work/base" "$work/head" "$work/src-base"
mkdir -p "$work"
# The base revision builds into the same target folder (dependencies are shared); its binary
# is copied aside before the working tree's build replaces it.
git worktree add --detach --quiet "$work/src-base" "$base"
trap 'git worktree remove --force "$work/src-base" 2>/dev/null || true' EXIT
# Cargo keys this package's units by its path relative to the workspace, so the base's build
# script and its output are now the recorded ones, and the working tree's would not run again
# (its environment, such as the source digest, would be the base's): remove this package's own
# build-script units and fingerprints (not the dependencies'), before and after the base build.
forget_own() { rm -rf target/debug/build/tendon-bench-* target/debug/.fingerprint/tendon-bench-*; }
forget_own
(cd "$work/src-base" && CARGO_TARGET_DIR="$root/target" cargo build --quiet --bin tendon-bench)
cp target/debug/tendon-bench "$work/tendon-bench-base"
forget_own
cargo build --quiet --bin tendon-bench
cp target/debug/tendon-bench "$work/tendon-bench-head"
echo "base $(git rev-parse --short "$base"), head $(git rev-parse --short HEAD)$(git diff --quiet || echo ' + uncommitted changes')"
"$work/tendon-bench-base" run --default-scale quick --out "$work/base" "${extra[@]}" >"$work/base.log" 2>&1 || echo "base run exit $? (see $work/base.log)"
"$work/tendon-bench-head" run --default-scale quick --out "$work/head" "${extra[@]}" >"$work/head.log" 2>&1 || echo "head run exit $? (see $work/head.log)"
python3 - "$work/base" "$work/head" <<'EOF'
import pathlib, sys
base, head = map(pathlib.Path, sys.argv[1:])
compared = (".csv", ".toml", ".yml", ".yaml", ".md", ".json", ".svg", ".png", ".jpg")
# Files whose content is the run itself: when, how long, which build.
run_records = {"stage.json", "run.json", "session.json", "report.html"}
def mask(b, d):
    t = b.decode(errors="replace").replace(str(d.resolve()), "<OUT>").replace(str(d), "<OUT>")
    out = []
    for l in t.split("\n"):
        c = l.split(" | ")
        if l.startswith("| ") and len(c) == 5 and c[2] in ("ran", "skipped"):
            c[3] = "<s>"
        out.append(" | ".join(c))
    return "\n".join(out).encode()
def files(d):
    return {p.relative_to(d) for p in d.rglob("*") if p.is_file()}
a, b = files(base), files(head)
same = differ = 0
skipped = set()
for rel in sorted(a | b):
    if rel.suffix not in compared or rel.name in run_records:
        skipped.add(rel.suffix or rel.name)
        continue
    if rel not in a or rel not in b:
        print(f"only in {'base' if rel in a else 'head'}: {rel}")
        differ += 1
        continue
    x, y = (base / rel).read_bytes(), (head / rel).read_bytes()
    if rel.suffix == ".md":
        # report.md names its output folder and the stages' times (the 4th cell of the stage
        # table's rows), which differ from run to run.
        x, y = (mask(v, d) for v, d in ((x, base), (y, head)))
    if x == y:
        same += 1
        continue
    differ += 1
    if rel.suffix in (".png", ".jpg"):
        print(f"differs: {rel} ({len(x)} → {len(y)} bytes)")
        continue
    xl, yl = x.decode(errors="replace").splitlines(), y.decode(errors="replace").splitlines()
    first = next((i for i, (p, q) in enumerate(zip(xl, yl)) if p != q), min(len(xl), len(yl)))
    print(f"differs: {rel} (first at line {first + 1})")
    print(f"  base: {xl[first] if first < len(xl) else '<end>'}")
    print(f"  head: {yl[first] if first < len(yl) else '<end>'}")
print(f"{same} files identical, {differ} differ; not compared: {', '.join(sorted(skipped))}")
sys.exit(1 if differ else 0)
EOF
