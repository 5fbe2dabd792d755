//! Unit tests of the chart and network renderers (through the public functions).

use super::*;
use crate::error::FneError;
use std::path::Path;

fn example_figure() -> Figure {
    let x: Vec<f64> = (0..30).map(|i| 0.1 + 0.2 * f64::from(i)).collect();
    let exact: Vec<f64> = x.iter().map(|f| (-f).exp()).collect();
    let noisy: Vec<f64> = exact
        .iter()
        .enumerate()
        .map(|(i, p)| p * (1.0 + 0.1 * ((i as f64) * 1.7).sin()))
        .collect();
    let err: Vec<f64> = noisy.iter().map(|p| 0.15 * p + 1e-4).collect();
    let mut fig = Figure::new("P(f) test", "f / <f>", "P(f)");
    fig.y_scale = Scale::Log;
    fig.series
        .push(Series::points("sampled", x.clone(), noisy, Some(err)));
    fig.series.push(Series::line("exp(-f)", x, exact));
    fig
}

#[test]
fn figure_with_points_line_and_log_axis() {
    let svg = render_svg_string(&example_figure()).unwrap();
    assert!(svg.contains("<svg"));
    assert!(svg.contains("P(f) test"));
    assert!(svg.contains("sampled"));
    assert!(svg.contains("exp(-f)"));
    assert!(svg.contains("f / &lt;f&gt;"));
}

#[test]
fn empty_and_nan_series_do_not_panic() {
    let mut fig = Figure::new("empty", "x", "y");
    fig.series
        .push(Series::points("none", vec![], vec![], Some(vec![])));
    fig.series.push(Series::line("", vec![], vec![]));
    assert!(render_svg_string(&fig).unwrap().contains("<svg"));

    for xs in [Scale::Linear, Scale::Log] {
        for ys in [Scale::Linear, Scale::Log] {
            let mut fig = Figure::new("nan", "x", "y");
            fig.x_scale = xs;
            fig.y_scale = ys;
            let nan = vec![f64::NAN; 5];
            fig.series.push(Series::points(
                "p",
                nan.clone(),
                nan.clone(),
                Some(nan.clone()),
            ));
            fig.series.push(Series::line("l", nan.clone(), nan.clone()));
            fig.series
                .push(Series::dashed("d", nan.clone(), nan.clone()));
            fig.series.push(Series::step("s", nan.clone(), nan.clone()));
            // Nothing is drawable: an empty pair of axes.
            let svg = render_svg_string(&fig).unwrap();
            assert!(svg.contains("<svg") && !svg.contains("NaN"));
        }
    }
}

#[test]
fn odd_data_does_not_panic() {
    let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
        (vec![1.0], vec![1.0]),
        (vec![0.0, 0.0], vec![0.0, 0.0]),
        (vec![-1.0, 2.0, f64::INFINITY], vec![0.0, -3.0, 1.0]),
        (vec![1e-300, 1e300], vec![1e300, 1e-300]),
        (vec![5e-324, 1e-320], vec![1e308, f64::MAX]),
        (vec![-f64::MAX, f64::MAX], vec![f64::MAX, -f64::MAX]),
        (vec![1.0, 1.0 + 1e-15], vec![5.0, 5.0]),
    ];
    for (x, y) in cases {
        for style in [
            SeriesStyle::Points,
            SeriesStyle::Line,
            SeriesStyle::Dashed,
            SeriesStyle::Step,
        ] {
            for xs in [Scale::Linear, Scale::Log] {
                for ys in [Scale::Linear, Scale::Log] {
                    let fig = Figure {
                        x_scale: xs,
                        y_scale: ys,
                        series: vec![Series {
                            label: "s".into(),
                            x: x.clone(),
                            y: y.clone(),
                            yerr: Some(vec![0.5; x.len()]),
                            style,
                        }],
                        ..Figure::default()
                    };
                    let svg = render_svg_string(&fig)
                        .unwrap_or_else(|e| panic!("{x:?} {y:?} {style:?} {xs:?} {ys:?}: {e}"));
                    assert!(
                        !svg.contains("NaN") && !svg.contains("inf"),
                        "{x:?} {y:?} {style:?} {xs:?} {ys:?} {}",
                        svg.lines()
                            .filter(|l| l.contains("NaN") || l.contains("inf"))
                            .take(3)
                            .collect::<Vec<_>>()
                            .join("\n")
                    );
                }
            }
        }
    }
}

#[test]
fn invalid_settings_are_errors() {
    let mut fig = example_figure();
    fig.series[0].y.pop();
    assert!(render_svg_string(&fig).is_err());
    let mut fig = example_figure();
    fig.y_range = Some((0.0, 1.0)); // log axis
    assert!(render_svg_string(&fig).is_err());
    let mut fig = example_figure();
    fig.x_range = Some((2.0, 1.0));
    assert!(render_svg_string(&fig).is_err());
    let mut fig = example_figure();
    fig.x_range = Some((1.0, 1.0 + 1e-15));
    assert!(render_svg_string(&fig).is_err());
    let mut fig = example_figure();
    fig.width = 10;
    assert!(render_svg_string(&fig).is_err());
}

#[test]
fn explicit_ranges_clip_data() {
    let mut fig = example_figure();
    fig.x_range = Some((1.0, 3.0));
    fig.y_range = Some((0.1, 0.5));
    fig.series.push(Series::step(
        "hist",
        vec![0.5, 1.5, 2.5, 3.5],
        vec![0.3, 0.2, 0.0, 0.05],
    ));
    fig.series
        .push(Series::dashed("guide", vec![0.0, 5.0], vec![1.0, 1e-3]));
    let svg = render_svg_string(&fig).unwrap();
    assert!(svg.contains("hist") && svg.contains("guide"));
}

#[test]
fn writes_file_atomically() {
    let dir = std::env::temp_dir().join(format!("fne-plot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fig.svg");
    render_svg(&example_figure(), &path).unwrap();
    assert!(std::fs::read_to_string(&path).unwrap().starts_with("<svg"));
    assert!(!path.with_extension("svg.tmp").exists());
    let bad = dir.join("no-such-dir").join("fig.svg");
    assert!(matches!(
        render_svg(&example_figure(), &bad),
        Err(FneError::Write { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn stroke_widths(svg: &str) -> Vec<f64> {
    svg.lines()
        .filter(|l| l.starts_with("<line"))
        .map(|l| {
            let i = l.find("stroke-width=\"").unwrap() + "stroke-width=\"".len();
            let j = l[i..].find('"').unwrap();
            l[i..i + j].parse().unwrap()
        })
        .collect()
}

#[test]
fn network_widths_scale_with_force() {
    let pic = NetworkPicture {
        title: "three disks".into(),
        disks: vec![([0.0, 0.0], 1.0), ([2.0, 0.0], 1.0), ([1.0, 1.732], 1.0)],
        segments: vec![
            Segment {
                a: [0.0, 0.0],
                b: [2.0, 0.0],
                force: 1.0,
            },
            Segment {
                a: [2.0, 0.0],
                b: [1.0, 1.732],
                force: 2.0,
            },
            Segment {
                a: [1.0, 1.732],
                b: [0.0, 0.0],
                force: 4.0,
            },
        ],
        size: 400,
    };
    let svg = render_network_svg_string(&pic).unwrap();
    assert!(svg.contains("<svg") && svg.contains("three disks"));
    assert_eq!(svg.matches("<circle").count(), 3);
    let w = stroke_widths(&svg);
    assert_eq!(w.len(), 3);
    assert!((w[1] / w[0] - 2.0).abs() < 1e-3, "{w:?}");
    assert!((w[2] / w[0] - 4.0).abs() < 1e-3, "{w:?}");
    // Largest width is 0.6 × the smallest radius in pixels (read from the circles).
    let radii: Vec<f64> = svg
        .match_indices(" r=\"")
        .map(|(i, m)| {
            let rest = &svg[i + m.len()..];
            rest[..rest.find('"').unwrap()].parse::<f64>().unwrap()
        })
        .collect();
    assert_eq!(radii.len(), 3);
    let rmin = radii.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((w[2] - 0.6 * rmin).abs() < 1e-2, "{w:?} vs radius {rmin}");
}

#[test]
fn network_degenerate_inputs() {
    for pic in [
        NetworkPicture {
            title: String::new(),
            disks: vec![],
            segments: vec![],
            size: 100,
        },
        NetworkPicture {
            title: "<&>".into(),
            disks: vec![([f64::NAN, 0.0], 1.0), ([0.0, 0.0], -1.0)],
            segments: vec![Segment {
                a: [0.0, 0.0],
                b: [1.0, 0.0],
                force: f64::NAN,
            }],
            size: 100,
        },
        NetworkPicture {
            title: String::new(),
            disks: vec![([0.0, 0.0], 1.0)],
            segments: vec![Segment {
                a: [0.0, 0.0],
                b: [0.0, 0.0],
                force: 0.0,
            }],
            size: 100,
        },
    ] {
        let svg = render_network_svg_string(&pic).unwrap();
        assert!(svg.contains("<svg"));
        assert!(!svg.contains("NaN"));
    }
    let pic = NetworkPicture {
        title: String::new(),
        disks: vec![],
        segments: vec![],
        size: 1,
    };
    assert!(render_network_svg_string(&pic).is_err());
}

/// Renders example figures to /tmp for a visual check: `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn example_files() {
    let mut fig = example_figure();
    fig.title = "Force distribution, triangular packing (N = 1024)".into();
    fig.x_label = "f / ⟨f⟩".into();
    let x: Vec<f64> = (0..24).map(|i| 0.125 + 0.25 * f64::from(i)).collect();
    let h: Vec<f64> = x
        .iter()
        .map(|f| 1.2 * f * (-1.1 * f * f).exp() + 0.02 * (-f).exp())
        .collect();
    fig.series.push(Series::step("histogram", x.clone(), h));
    let g: Vec<f64> = x.iter().map(|f| 0.5 * (-0.5 * f).exp()).collect();
    fig.series.push(Series::dashed("exp(−f/2)/2", x, g));
    render_svg(&fig, Path::new("/tmp/plot-example.svg")).unwrap();

    let mut lin = example_figure();
    lin.y_scale = Scale::Linear;
    lin.title = "Linear axes".into();
    render_svg(&lin, Path::new("/tmp/plot-example-linear.svg")).unwrap();

    let x: Vec<f64> = (1..40).map(|i| 1.3f64.powi(i)).collect();
    let mut ll = Figure::new("Log–log, rising", "N", "time (s)");
    ll.x_scale = Scale::Log;
    ll.y_scale = Scale::Log;
    ll.width = 500;
    ll.height = 360;
    ll.series.push(Series::points(
        "measured",
        x.clone(),
        x.iter().map(|n| 1e-3 * n.powf(1.5)).collect(),
        None,
    ));
    ll.series.push(Series::line(
        "N^1.5",
        x.clone(),
        x.iter().map(|n| 1e-3 * n.powf(1.5)).collect(),
    ));
    ll.series.push(Series::points(
        "other",
        x.clone(),
        x.iter().map(|n| 2e-3 * n).collect(),
        None,
    ));
    render_svg(&ll, Path::new("/tmp/plot-example-loglog.svg")).unwrap();

    // A small triangular patch with pseudo-random forces.
    let mut disks = Vec::new();
    for j in 0..6 {
        for i in 0..7 {
            let x = f64::from(i) * 2.0 + if j % 2 == 1 { 1.0 } else { 0.0 };
            let y = f64::from(j) * 3f64.sqrt();
            disks.push(([x, y], 1.0 - 0.15 * f64::from((i * 7 + j * 3) % 3) / 2.0));
        }
    }
    let mut segments = Vec::new();
    for (k, (a, ra)) in disks.iter().enumerate() {
        for (b, rb) in disks.iter().skip(k + 1) {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            if d < ra + rb + 0.3 {
                let f = (((k as f64) * 12.9898 + b[0] * 78.233).sin() * 43758.5453)
                    .fract()
                    .abs();
                segments.push(Segment {
                    a: *a,
                    b: *b,
                    force: -f.ln(),
                });
            }
        }
    }
    let pic = NetworkPicture {
        title: "Force network".into(),
        disks,
        segments,
        size: 600,
    };
    render_network_svg(&pic, Path::new("/tmp/network-example.svg")).unwrap();
}

#[test]
fn validate_names_the_field_and_rendering_reports_the_same_problem() {
    let setting = |fig: &Figure| match fig.validate() {
        Err(FneError::Setting { name, problem }) => (name, problem),
        other => panic!("{other:?}"),
    };
    assert!(example_figure().validate().is_ok());
    let mut fig = example_figure();
    fig.width = 10;
    assert_eq!(setting(&fig).0, "width");
    let mut fig = example_figure();
    fig.height = 20_001;
    assert_eq!(setting(&fig).0, "height");
    let mut fig = example_figure();
    fig.series[0].y.pop();
    let (name, problem) = setting(&fig);
    assert_eq!(name, "series");
    assert_eq!(problem, "series 'sampled': x has 30 values but y has 29");
    let mut fig = example_figure();
    fig.x_range = Some((f64::NAN, 1.0));
    assert_eq!(setting(&fig).0, "x_range");
    let mut fig = example_figure();
    fig.y_range = Some((0.0, 1.0)); // log axis
    let (name, problem) = setting(&fig);
    assert_eq!(name, "y_range");
    let e = render_svg_string(&fig).unwrap_err();
    assert!(matches!(e, FneError::Write { .. }));
    assert_eq!(
        e.to_string(),
        format!("<svg in memory>: cannot write: {problem}")
    );

    let mut pic = NetworkPicture {
        title: String::new(),
        disks: vec![],
        segments: vec![],
        size: 100,
    };
    assert!(pic.validate().is_ok());
    pic.size = 49;
    assert!(matches!(pic.validate(), Err(FneError::Setting { name, .. }) if name == "size"));
    assert_eq!(
        render_network_svg_string(&pic).unwrap_err().to_string(),
        "<svg in memory>: cannot write: picture size 49 pixels is outside 50..=20000"
    );
}
