//! Unit tests of the figures of fne's outputs.

use super::*;

#[test]
fn guide_specs() {
    assert_eq!(
        Guide::parse("4").unwrap(),
        Guide {
            class: None,
            exponent: 4.0
        }
    );
    assert_eq!(
        Guide::parse("typeI=3.5").unwrap(),
        Guide {
            class: Some("typeI".into()),
            exponent: 3.5
        }
    );
    assert!(Guide::parse("typeI=").is_err());
    assert!(Guide::parse("x").is_err());
    assert!(Guide::parse("inf").is_err());
}

#[test]
fn anchor_recovers_the_prefactor_and_is_weighted() {
    // exact points on 0.7 g^3, plus one wild point with a huge error bar
    let mut pts: Vec<(f64, f64, f64)> = (1..=6)
        .map(|k| {
            let g = 0.05 * k as f64;
            let p = 0.7 * g.powi(3);
            (g, p, 0.01 * p)
        })
        .collect();
    let c = anchor(&pts, 3.0).unwrap();
    assert!((c - 0.7).abs() < 1e-12, "{c}");
    pts.push((0.4, 100.0, 1e6));
    let c = anchor(&pts, 3.0).unwrap();
    assert!((c - 0.7).abs() < 1e-3, "{c}");
    // the wrong exponent does not reproduce the prefactor
    assert!((anchor(&pts[..6], 4.0).unwrap() - 0.7).abs() > 0.5);
    assert!(anchor(&[], 3.0).is_none());
}

#[test]
fn inside_the_box() {
    let l = [2.0, 1.0];
    assert!(inside([2.0, 1.0], l) && !inside([2.1, 0.5], l));
}

#[test]
fn validate_names_the_field() {
    let o = PdfOptions {
        scaled: true,
        exact: vec!["snooker3-wall".into()],
        ..Default::default()
    };
    assert!(matches!(o.validate(), Err(FneError::Setting { name, .. }) if name == "exact"));
    let o = PdfOptions {
        exact: vec!["nonsense".into()],
        ..Default::default()
    };
    assert!(matches!(o.validate(), Err(FneError::Setting { name, .. }) if name == "exact"));
    assert!(PdfOptions::default().validate().is_ok());
    let g = Guide {
        class: None,
        exponent: f64::NAN,
    };
    assert!(matches!(g.validate(), Err(FneError::Setting { name, .. }) if name == "guides"));
    assert!(Guide::parse("typeI=4").unwrap().validate().is_ok());
}

#[test]
fn periodic_network_stays_in_the_box() {
    let file = crate::geometry::generate::hexagonal(4, 4, 0.0, 1.0).unwrap();
    let p = Packing::from_file(file, Path::new("hex4")).unwrap();
    let l = p.periodic_box.clone().unwrap();
    let forces: Vec<f64> = (0..p.contacts.len()).map(|k| 1.0 + k as f64).collect();
    let pic = network_picture(&p, &forces, "t").unwrap();
    let eps = 1e-9;
    for s in &pic.segments {
        for q in [s.a, s.b] {
            assert!(q[0] >= -eps && q[0] <= l[0] + eps && q[1] >= -eps && q[1] <= l[1] + eps);
        }
    }
    // every contact is drawn, the boundary-crossing ones in two pieces whose lengths add
    // up to the branch length
    let mut total = 0.0;
    for s in &pic.segments {
        total += ((s.b[0] - s.a[0]).powi(2) + (s.b[1] - s.a[1]).powi(2)).sqrt();
    }
    let want: f64 = p.contacts.iter().map(|c| c.branch_length).sum();
    assert!((total - want).abs() < 1e-9 * want, "{total} vs {want}");
    assert!(pic.segments.len() > p.contacts.len());
}

#[test]
fn several_exact_curves_and_scaled_refuses_them() {
    let rows = |c: &str| {
        (0..4)
            .map(|b| HistogramRow {
                class: c.into(),
                bin: b,
                f_lo: 0.5 * b as f64,
                f_hi: 0.5 * (b + 1) as f64,
                count: 10,
                density: 0.5,
                density_se: 0.05,
                x_lo: 0.5 * b as f64,
                x_hi: 0.5 * (b + 1) as f64,
                density_x: 0.5,
                density_x_se: 0.05,
            })
            .collect::<Vec<_>>()
    };
    let h = vec![("wall".to_string(), rows("wall"))];
    let mut o = PdfOptions {
        exact: vec!["snooker3-interparticle".into(), "snooker3-wall".into()],
        ..Default::default()
    };
    let fig = pdf_figure(&h, &o).unwrap();
    let labels: Vec<&str> = fig.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "wall",
            "exact: snooker3-interparticle",
            "exact: snooker3-wall"
        ]
    );
    o.scaled = true;
    assert!(pdf_figure(&h, &o).is_err());
    o.scaled = false;
    o.exact = vec!["nonsense".into()];
    assert!(pdf_figure(&h, &o).is_err());
}
