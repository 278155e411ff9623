//! The report renders in headless Chromium: every plot present with drawn content, no failed
//! resource, no console error; a screenshot is saved under the test's output folder.

use crate::browser;
use browser::{test_output_dir, Browser, CHECK_FIGURES_JS};
use tendon_bench::plot::{Chart, Series};
use tendon_bench::report::{AlertLevel, Block, Document, Section};

#[test]
fn sample_report_renders_in_chromium() {
    let chart =
        Chart::new("μ", "θ (°)", "μ").with(Series::line("fit", vec![(0.0, 0.2), (10.0, 0.3)], 0));
    let mut d = Document::new("Sample", "browser harness check");
    let mut s = Section::new("Plots");
    s.push(Block::Svg {
        svg: chart.to_svg().unwrap(),
        caption: "svg chart".into(),
        file: None,
    });
    s.push(Block::Png {
        png: chart.to_png().unwrap(),
        caption: "png chart".into(),
        file: None,
    });
    s.alert(AlertLevel::Warning, "a warning");
    d.sections.push(s);
    let dir = test_output_dir("report_browser");
    let page = dir.join("sample.html");
    std::fs::write(&page, d.to_html()).unwrap();
    let mut b = Browser::launch().expect("chromium");
    b.open(&page).unwrap();
    let figs = b.eval(CHECK_FIGURES_JS).unwrap();
    let figs = figs.as_array().unwrap();
    assert_eq!(figs.len(), 2, "{figs:?}");
    for f in figs {
        assert!(
            f["shapes"].as_u64().unwrap() > 0 && f["width"].as_f64().unwrap() > 100.0,
            "{f}"
        );
    }
    let shot = b.screenshot().unwrap();
    std::fs::write(dir.join("sample.png"), &shot).unwrap();
    assert!(shot.len() > 1000);
    assert!(b.problems().is_empty(), "{:?}", b.problems());
}
