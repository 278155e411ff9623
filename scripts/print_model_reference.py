#!/usr/bin/env python3
"""Independent reference for `tendon-bench print-model fit`: statsmodels OLS with sum-to-zero
(`C(x, Sum)`) coding, ANOVA type I (sequential) and type III (adjusted) sums of squares, F,
p-values, R², adjusted R², coefficients and their standard errors (the last level of each factor
derived as minus the sum of the others, its SE from statsmodels' covariance matrix).

Input: the synthetic measurement sets checked in under datasets/print-model/ (made by
`tendon-bench print-model simulate`, see datasets/print-model/SOURCE.md).
Output: datasets/print-model/reference_statsmodels.json (golden values for
tests/it/print_model_reference.rs).

Usage: python3 scripts/print_model_reference.py   (installs statsmodels and pandas with pip if missing)
"""
import json
import os
import subprocess
import sys

try:
    import pandas as pd
    import statsmodels
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm
except ImportError:
    subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", "statsmodels", "pandas"])
    import pandas as pd
    import statsmodels
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

import numpy as np
import scipy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "datasets", "print-model")
FACTORS = ["printer", "resin", "orientation_deg", "layer_height_mm", "channel_dia_mm"]
RESPONSES = ["diameter_mm", "channel_a_score", "channel_b_score", "prongs_score", "pins_score"]
DATASETS = ["synthetic_balanced.csv", "synthetic_unbalanced.csv"]


def term(f):
    return f"C({f}, Sum)"


def fit(df, response):
    formula = f"{response} ~ " + " + ".join(term(f) for f in FACTORS)
    m = smf.ols(formula, data=df, missing="drop").fit()
    a1 = anova_lm(m, typ=1)
    a3 = anova_lm(m, typ=3)
    anova = {}
    for f in FACTORS:
        anova[f] = {
            "df": int(a1.loc[term(f), "df"]),
            "seq_ss": float(a1.loc[term(f), "sum_sq"]),
            "adj_ss": float(a3.loc[term(f), "sum_sq"]),
            "f": float(a3.loc[term(f), "F"]),
            "p": float(a3.loc[term(f), "PR(>F)"]),
        }
    cov = m.cov_params()
    coefs = [{"factor": "constant", "level": "", "coef": float(m.params["Intercept"]), "se": float(m.bse["Intercept"])}]
    for f in FACTORS:
        levels = sorted(df.loc[df[response].notna(), f].unique())
        names = [f"{term(f)}[S.{l}]" for l in levels[:-1]]
        for l, n in zip(levels[:-1], names):
            coefs.append({"factor": f, "level": l, "coef": float(m.params[n]), "se": float(m.bse[n])})
        ones = np.ones(len(names))
        block = cov.loc[names, names].values
        coefs.append({
            "factor": f,
            "level": levels[-1],
            "coef": float(-m.params[names].sum()),
            "se": float(np.sqrt(ones @ block @ ones)),
        })
    return {
        "n": int(m.nobs),
        "df_error": int(m.df_resid),
        "error_ss": float(m.ssr),
        "r_squared": float(m.rsquared),
        "r_squared_adj": float(m.rsquared_adj),
        "model_f": float(m.fvalue),
        "model_p": float(m.f_pvalue),
        "anova": anova,
        "coefficients": coefs,
    }


def main():
    out = {
        "generator": "scripts/print_model_reference.py",
        "statsmodels": statsmodels.__version__,
        "pandas": pd.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "datasets": {},
    }
    for name in DATASETS:
        # Factor levels as the text the file holds (canonical keys), so levels sort as in the tool.
        df = pd.read_csv(os.path.join(DATA, name), dtype={f: str for f in FACTORS})
        out["datasets"][name] = {r: fit(df, r) for r in RESPONSES}
    path = os.path.join(DATA, "reference_statsmodels.json")
    with open(path + ".tmp", "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    os.replace(path + ".tmp", path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
