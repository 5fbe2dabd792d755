//! Pictures of a force network drawn on its packing, written as SVG directly (plotters
//! cannot draw fractional stroke widths). Steps: keep the drawable disks and contacts, fit
//! the frame to them ([`bounding_box`], [`Layout`]), then write the title, the disks, the
//! caption and the contacts.

use std::fmt::Write as _;
use std::path::Path;

use crate::plot::draw_error::{DrawError, IN_MEMORY, MAX_SIDE, MIN_PICTURE_SIZE};
use crate::plot::font::FONT_FAMILY;

/// One contact of a force network: a segment from `a` to `b` (usually the two particle
/// centres) carrying the force `force`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start point (x, y), in the packing's length units.
    pub a: [f64; 2],
    /// End point (x, y), in the packing's length units.
    pub b: [f64; 2],
    /// Force carried, in force units: > 0 repulsive (black), < 0 attractive (blue), zero or
    /// non-finite not drawn.
    pub force: f64,
}

/// A force network drawn on its packing: `disks` are (centre, radius); the longer side of the
/// picture is `size` pixels (50..=20000).
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkPicture {
    /// Title above the picture (empty: none).
    pub title: String,
    /// Particles as (centre (x, y), radius), in the packing's length units; disks with a
    /// non-finite centre or a radius that is not positive and finite are not drawn.
    pub disks: Vec<([f64; 2], f64)>,
    /// Contacts, drawn in this order over the disks.
    pub segments: Vec<Segment>,
    /// Longer side of the drawing (without title and caption), in pixels, 50..=20000.
    pub size: u32,
}

impl NetworkPicture {
    /// Checks what the render functions refuse because of the settings: a `size` outside
    /// 50..=20000 pixels. (They also refuse coordinates whose extent overflows f64.)
    pub fn validate(&self) -> crate::Result<()> {
        self.check_size().map_err(DrawError::into_setting)
    }

    /// The size check of [`validate`](Self::validate), as the drawing code reports it.
    fn check_size(&self) -> Result<(), DrawError> {
        if (MIN_PICTURE_SIZE..=MAX_SIDE).contains(&self.size) {
            Ok(())
        } else {
            Err(DrawError::PictureSize { size: self.size })
        }
    }
}

/// Draws the force network on its packing and writes it atomically to `path`. A picture
/// that cannot be drawn is a [`FneError::Write`](crate::FneError::Write) of `path`.
pub fn render_network_svg(pic: &NetworkPicture, path: &Path) -> crate::Result<()> {
    let svg = network_svg(pic).map_err(|e| e.at(path))?;
    crate::io::write_atomic(path, svg.as_bytes())
}

/// Draws the force network on its packing as an SVG document in memory.
///
/// Disks are grey circle outlines; each contact is a line whose stroke width is proportional
/// to |force| / max |force|, the largest being 0.6 × the smallest disk radius (in pixels).
/// Contacts with negative (attractive) forces are drawn in blue; zero or non-finite ones not
/// at all. The frame is fitted to the disks (to the segments if there are no disks) with
/// equal scales on both axes and y pointing up.
pub fn render_network_svg_string(pic: &NetworkPicture) -> crate::Result<String> {
    network_svg(pic).map_err(|e| e.at(Path::new(IN_MEMORY)))
}

/// `s` with the XML special characters escaped and control characters (except tab and
/// newline) dropped.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => {}
            c => out.push(c),
        }
    }
    out
}

/// Draws `pic` as an SVG document: frame, title, disks, caption, contacts.
fn network_svg(pic: &NetworkPicture) -> Result<String, DrawError> {
    pic.check_size()?;
    let (disks, segs) = drawable_parts(pic);
    let (bb, w, h) = bounding_box(&disks, &segs)?;
    let lay = Layout::new(pic, &disks, &segs, bb, w, h);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg width="{}" height="{}" viewBox="0 0 {cw:.2} {ch:.2}" xmlns="http://www.w3.org/2000/svg">"#,
        lay.cw.ceil() as u64,
        lay.ch.ceil() as u64,
        cw = lay.cw,
        ch = lay.ch,
    );
    let _ = writeln!(
        svg,
        r#"<rect x="0" y="0" width="{:.2}" height="{:.2}" fill="white"/>"#,
        lay.cw, lay.ch
    );
    write_title(&mut svg, &lay, &pic.title);
    write_disks(&mut svg, &lay, &disks);
    write_caption(&mut svg, &lay);
    write_contacts(&mut svg, &lay, &segs);
    let _ = writeln!(svg, "</svg>");
    Ok(svg)
}

/// The disks and contacts that can be drawn: finite coordinates, radius > 0, force finite
/// and non-zero.
fn drawable_parts(pic: &NetworkPicture) -> (Vec<([f64; 2], f64)>, Vec<Segment>) {
    let finite2 = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let disks = pic
        .disks
        .iter()
        .copied()
        .filter(|(c, r)| finite2(c) && r.is_finite() && *r > 0.0)
        .collect();
    let segs = pic
        .segments
        .iter()
        .copied()
        .filter(|s| finite2(&s.a) && finite2(&s.b) && s.force.is_finite() && s.force != 0.0)
        .collect();
    (disks, segs)
}

/// Bounding box [x_min, x_max, y_min, y_max] of the disks (or of the segments, or the unit
/// square), with its width and height; a box of zero width or height is widened to a square.
fn bounding_box(
    disks: &[([f64; 2], f64)],
    segs: &[Segment],
) -> Result<([f64; 4], f64, f64), DrawError> {
    let mut bb = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut grow = |x: f64, y: f64| {
        bb[0] = bb[0].min(x);
        bb[1] = bb[1].max(x);
        bb[2] = bb[2].min(y);
        bb[3] = bb[3].max(y);
    };
    if !disks.is_empty() {
        for (c, r) in disks {
            grow(c[0] - r, c[1] - r);
            grow(c[0] + r, c[1] + r);
        }
    } else if !segs.is_empty() {
        for s in segs {
            grow(s.a[0], s.a[1]);
            grow(s.b[0], s.b[1]);
        }
    } else {
        grow(0.0, 0.0);
        grow(1.0, 1.0);
    }
    let mut w = bb[1] - bb[0];
    let mut h = bb[3] - bb[2];
    if !(w.is_finite() && h.is_finite()) {
        return Err(DrawError::CoordinatesTooLarge);
    }
    if w <= 0.0 && h <= 0.0 {
        w = 1.0;
        h = 1.0;
        bb[0] -= 0.5;
        bb[2] -= 0.5;
    } else if w <= 0.0 {
        bb[0] -= 0.5 * h;
        w = h;
    } else if h <= 0.0 {
        bb[2] -= 0.5 * w;
        h = w;
    }
    Ok((bb, w, h))
}

/// Where things go in the picture (pixels; y grows downwards in SVG).
struct Layout {
    /// Bounding box of what is drawn, in packing units (see [`bounding_box`]).
    bb: [f64; 4],
    /// Margin round the drawing.
    margin: f64,
    /// Pixels per packing length unit.
    scale: f64,
    /// Height of the title band (0 without a title).
    title_h: f64,
    /// Height of the caption band (0 without contacts to draw).
    caption_h: f64,
    /// Width of the whole picture.
    cw: f64,
    /// Height of the whole picture.
    ch: f64,
    /// Largest |force| drawn, in force units (0 if none).
    f_max: f64,
    /// Stroke width of the contact with |force| = `f_max`.
    w_max: f64,
    /// Stroke width of the disk outlines.
    outline: f64,
}

impl Layout {
    /// The layout of `pic` with its drawable `disks` and `segs` in the box `bb` of width `w`
    /// and height `h` (packing units).
    fn new(
        pic: &NetworkPicture,
        disks: &[([f64; 2], f64)],
        segs: &[Segment],
        bb: [f64; 4],
        w: f64,
        h: f64,
    ) -> Self {
        let size = f64::from(pic.size);
        let r_min = disks.iter().map(|d| d.1).fold(f64::INFINITY, f64::min);
        // The widest stroke is 0.6 of the smallest disk radius; the margin holds half of it
        // (round caps reach w/2 past a segment's end), so strokes ending on the bounding box
        // stay inside.
        let mut margin = (0.03 * size).max(4.0);
        let mut scale = (size - 2.0 * margin) / w.max(h);
        if r_min.is_finite() && 0.3 * r_min * scale + 2.0 > margin {
            margin = (0.3 * r_min * scale + 2.0).min(0.25 * size);
            scale = (size - 2.0 * margin) / w.max(h);
        }
        let title_h = if pic.title.is_empty() {
            0.0
        } else {
            (0.045 * size).clamp(14.0, 40.0) * 1.6
        };
        let f_max = segs.iter().map(|s| s.force.abs()).fold(0.0f64, f64::max);
        // A caption under the picture gives the force of the widest line.
        let caption_h = if f_max > 0.0 {
            (0.03 * size).clamp(10.0, 28.0) * 1.6
        } else {
            0.0
        };
        let r_min_px = r_min * scale;
        let r_min_px = if r_min_px.is_finite() {
            r_min_px
        } else {
            0.01 * size / 0.6
        };
        Layout {
            bb,
            margin,
            scale,
            title_h,
            caption_h,
            cw: w * scale + 2.0 * margin,
            ch: h * scale + 2.0 * margin + title_h + caption_h,
            f_max,
            w_max: 0.6 * r_min_px,
            outline: (0.06 * r_min_px).clamp(0.3, 1.5),
        }
    }

    /// Pixel x of the packing's x.
    fn tx(&self, x: f64) -> f64 {
        self.margin + (x - self.bb[0]) * self.scale
    }

    /// Pixel y of the packing's y (y up in the packing, down in SVG).
    fn ty(&self, y: f64) -> f64 {
        self.title_h + self.margin + (self.bb[3] - y) * self.scale
    }

    /// Font size at most `fs` at which `text` fits the width (DejaVu Sans averages about
    /// 0.6 em per character).
    fn fit(&self, fs: f64, text: &str) -> f64 {
        fs.min(0.95 * self.cw / (0.6 * text.chars().count().max(1) as f64))
    }
}

/// The title, centred in its band above the drawing.
fn write_title(svg: &mut String, lay: &Layout, title: &str) {
    if title.is_empty() {
        return;
    }
    let fs = lay.fit(lay.title_h / 1.6, title);
    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-family="{FONT_FAMILY}" font-size="{fs:.1}" fill="black">{}</text>"#,
        lay.cw / 2.0,
        lay.margin + 0.75 * lay.title_h,
        xml_escape(title)
    );
}

/// The disks as grey circle outlines.
fn write_disks(svg: &mut String, lay: &Layout, disks: &[([f64; 2], f64)]) {
    let _ = writeln!(
        svg,
        r##"<g fill="none" stroke="#8c8c8c" stroke-width="{:.3}">"##,
        lay.outline
    );
    for (c, r) in disks {
        let _ = writeln!(
            svg,
            r#"<circle cx="{:.3}" cy="{:.3}" r="{:.3}"/>"#,
            lay.tx(c[0]),
            lay.ty(c[1]),
            r * lay.scale
        );
    }
    let _ = writeln!(svg, "</g>");
}

/// The caption under the drawing, giving the force of the widest line (none without lines).
fn write_caption(svg: &mut String, lay: &Layout) {
    if lay.caption_h <= 0.0 {
        return;
    }
    let caption = format!(
        "line width proportional to force; widest line: f = {:.4}",
        lay.f_max
    );
    let fs = lay.fit(lay.caption_h / 1.6, &caption);
    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-family="{FONT_FAMILY}" font-size="{fs:.1}" fill="black">{}</text>"#,
        lay.cw / 2.0,
        lay.ch - 0.45 * lay.caption_h,
        xml_escape(&caption)
    );
}

/// The contacts as lines of width proportional to |force|, clipped to the band between the
/// title and the caption (nothing may cover them).
fn write_contacts(svg: &mut String, lay: &Layout, segs: &[Segment]) {
    let _ = writeln!(
        svg,
        r#"<clipPath id="fne-network-area"><rect x="0" y="{:.2}" width="{:.2}" height="{:.2}"/></clipPath>"#,
        lay.title_h,
        lay.cw,
        lay.ch - lay.title_h - lay.caption_h
    );
    let _ = writeln!(
        svg,
        r#"<g stroke-linecap="round" clip-path="url(#fne-network-area)">"#
    );
    if lay.f_max > 0.0 {
        for s in segs {
            let width = lay.w_max * s.force.abs() / lay.f_max;
            let colour = if s.force > 0.0 { "#000000" } else { "#1f5fbf" };
            let _ = writeln!(
                svg,
                r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{colour}" stroke-width="{width:.5}"/>"#,
                lay.tx(s.a[0]),
                lay.ty(s.a[1]),
                lay.tx(s.b[0]),
                lay.ty(s.b[1])
            );
        }
    }
    let _ = writeln!(svg, "</g>");
}
