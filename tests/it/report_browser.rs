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

/// The chart checks of the end-to-end test catch what they look for: a model-curve point
/// outside its declared domain (in `data-points` and in the drawn polyline), a measured point
/// without its error bar, two overlapping texts, and a page wider than the viewport — and pass a
/// chart without these.
#[test]
fn the_chart_checks_catch_what_they_look_for() {
    let domain = |s: Series| {
        s.with_data("kind", "model")
            .with_data("tension-min-n", "1")
            .with_data("tension-max-n", "3")
            .with_data("bend-min-deg", "10")
            .with_data("bend-max-deg", "30")
    };
    let good = Chart::new("good", "T (N)", "θ (°)")
        .with(domain(Series::line(
            "model",
            vec![(1.0, 10.0), (2.0, 20.0), (3.0, 30.0)],
            0,
        )))
        .with(
            Series::error_bars(
                "measured",
                vec![(1.5, 14.0), (2.5, 26.0)],
                vec![(13.0, 15.0), (25.0, 27.0)],
                1,
            )
            .with_data("kind", "measured"),
        );
    // A curve running past its domain's upper tension, and a measured point without a bar.
    let bad = Chart::new("bad", "T (N)", "θ (°)")
        .with(domain(Series::line(
            "model",
            vec![(1.0, 10.0), (2.0, 20.0), (3.5, 30.0)],
            0,
        )))
        .with(
            Series::error_bars(
                "measured",
                vec![(1.5, 14.0), (2.5, 26.0)],
                vec![(13.0, 15.0), (f64::NAN, 27.0)],
                1,
            )
            .with_data("kind", "measured"),
        );
    let overlapping = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"300\" height=\"60\">\
        <text x=\"10\" y=\"30\" font-size=\"14\">first label</text>\
        <text x=\"40\" y=\"34\" font-size=\"14\">second label</text></svg>";
    let mut d = Document::new("Checks", "negative cases");
    let mut s = Section::new("Charts");
    for (svg, caption) in [
        (good.to_svg().unwrap(), "good"),
        (bad.to_svg().unwrap(), "bad"),
        (overlapping.to_string(), "overlapping"),
    ] {
        s.push(Block::Svg {
            svg,
            caption: caption.into(),
            file: None,
        });
    }
    d.sections.push(s);
    let dir = test_output_dir("report_browser");
    let page = dir.join("checks.html");
    std::fs::write(&page, d.to_html()).unwrap();
    let mut b = Browser::launch().expect("chromium");
    b.open(&page).unwrap();
    b.set_viewport(1280, 1000).unwrap();
    let r = b.eval(&browser::check_charts_js()).unwrap();
    let r = r.as_array().unwrap();
    assert_eq!(r.len(), 3, "{r:?}");
    let (g, x, o) = (&r[0], &r[1], &r[2]);
    let empty = |v: &serde_json::Value| v.as_array().unwrap().is_empty();
    assert!(
        empty(&g["models"][0]["outside"]) && empty(&g["models"][0]["drawnOutside"]),
        "{g}"
    );
    assert!(
        empty(&g["measured"][0]["missing"]) && empty(&g["overlaps"]),
        "{g}"
    );
    assert_eq!(g["measured"][0]["bars"], 2, "{g}");
    assert_eq!(
        x["models"][0]["outside"].as_array().unwrap().len(),
        1,
        "{x}"
    );
    assert_eq!(
        x["models"][0]["drawnOutside"].as_array().unwrap().len(),
        1,
        "{x}"
    );
    assert_eq!(
        x["measured"][0]["missing"].as_array().unwrap().len(),
        1,
        "{x}"
    );
    assert_eq!(x["measured"][0]["bars"], 1, "{x}");
    assert_eq!(o["overlaps"].as_array().unwrap().len(), 1, "{o}");
    // Sideways overflow: a wide block counts, a wide table in its own scrolling box does not.
    let wide = dir.join("wide.html");
    std::fs::write(
        &wide,
        "<!DOCTYPE html><html><body style=\"margin:0\"><div style=\"overflow-x:auto\">\
         <table style=\"width:3000px\"><tr><td>wide table</td></tr></table></div>\
         <div id=\"wide\" style=\"width:2000px\">wide block</div></body></html>",
    )
    .unwrap();
    b.open(&wide).unwrap();
    b.set_viewport(1280, 1000).unwrap();
    let ov = b
        .eval(&browser::OVERFLOW_JS.replace("{width}", "1280"))
        .unwrap();
    assert!(ov["scrollWidth"].as_f64().unwrap() > 1280.0, "{ov}");
    assert_eq!(ov["wide"], serde_json::json!(["div"]), "{ov}");
    assert!(b.problems().is_empty(), "{:?}", b.problems());
}
