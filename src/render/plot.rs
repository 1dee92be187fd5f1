//! Line plots for the experiment reports, drawn with tiny-skia: axes with ticks, one polyline
//! per series (dashed for reference curves), a legend.

use std::path::Path;

use anyhow::{Context, Result};
use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};

use super::text::{draw_text, text_width};

pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: [u8; 3],
    /// Drawn dashed (analytic or reference curves).
    pub dashed: bool,
}

pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const W: u32 = 800;
const H: u32 = 500;
const LEFT: f32 = 80.0;
const RIGHT: f32 = 20.0;
const TOP: f32 = 40.0;
const BOTTOM: f32 = 50.0;

/// Distinct colours for series (tab10's first entries).
pub const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
];

impl LinePlot {
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut pixmap = Pixmap::new(W, H).context("plot size")?;
        pixmap.fill(Color::WHITE);
        let points = self.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let (xt, x0, x1) = ticks(x0, x1);
        let (yt, y0, y1) = ticks(y0, y1);
        let (pw, ph) = (W as f32 - LEFT - RIGHT, H as f32 - TOP - BOTTOM);
        let to_px = |x: f64, y: f64| {
            (
                LEFT + ((x - x0) / (x1 - x0)) as f32 * pw,
                TOP + ph - ((y - y0) / (y1 - y0)) as f32 * ph,
            )
        };
        let ink = Color::from_rgba8(30, 30, 30, 255);
        let grid = Color::from_rgba8(225, 225, 225, 255);
        for &x in &xt {
            let (px, _) = to_px(x, y0);
            line(&mut pixmap, &[(px, TOP), (px, TOP + ph)], grid, 1.0, false);
            let s = tick_label(x);
            draw_text(
                &mut pixmap,
                px - 0.5 * text_width(&s, 1.0),
                TOP + ph + 6.0,
                1.0,
                &s,
                ink,
            );
        }
        for &y in &yt {
            let (_, py) = to_px(x0, y);
            line(
                &mut pixmap,
                &[(LEFT, py), (LEFT + pw, py)],
                grid,
                1.0,
                false,
            );
            let s = tick_label(y);
            draw_text(
                &mut pixmap,
                LEFT - 6.0 - text_width(&s, 1.0),
                py - 4.0,
                1.0,
                &s,
                ink,
            );
        }
        let frame = [
            (LEFT, TOP),
            (LEFT + pw, TOP),
            (LEFT + pw, TOP + ph),
            (LEFT, TOP + ph),
            (LEFT, TOP),
        ];
        line(&mut pixmap, &frame, ink, 1.0, false);
        for s in &self.series {
            let px: Vec<(f32, f32)> = s
                .points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| to_px(x, y))
                .collect();
            let [r, g, b] = s.colour;
            line(
                &mut pixmap,
                &px,
                Color::from_rgba8(r, g, b, 255),
                2.0,
                s.dashed,
            );
        }
        draw_text(&mut pixmap, LEFT, 12.0, 2.0, &self.title, ink);
        let xl = &self.x_label;
        draw_text(
            &mut pixmap,
            LEFT + 0.5 * (pw - text_width(xl, 1.0)),
            H as f32 - 20.0,
            1.0,
            xl,
            ink,
        );
        draw_text(&mut pixmap, 4.0, TOP - 14.0, 1.0, &self.y_label, ink);
        // legend, top left inside the axes
        for (k, s) in self.series.iter().enumerate() {
            let y = TOP + 12.0 + 14.0 * k as f32;
            let [r, g, b] = s.colour;
            line(
                &mut pixmap,
                &[(LEFT + 10.0, y + 4.0), (LEFT + 34.0, y + 4.0)],
                Color::from_rgba8(r, g, b, 255),
                2.0,
                s.dashed,
            );
            draw_text(&mut pixmap, LEFT + 40.0, y, 1.0, &s.label, ink);
        }
        pixmap
            .save_png(path)
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

fn line(pixmap: &mut Pixmap, pts: &[(f32, f32)], colour: Color, width: f32, dashed: bool) {
    if pts.len() < 2 {
        return;
    }
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0, pts[0].1);
    for &(x, y) in &pts[1..] {
        pb.line_to(x, y);
    }
    let Some(path) = pb.finish() else {
        return;
    };
    let mut paint = Paint::default();
    paint.set_color(colour);
    paint.anti_alias = true;
    let stroke = Stroke {
        width,
        dash: if dashed {
            StrokeDash::new(vec![8.0, 5.0], 0.0)
        } else {
            None
        },
        ..Stroke::default()
    };
    pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
}

/// "Nice" ticks (steps of 1, 2 or 5 times a power of ten) covering [lo, hi]; returns the ticks
/// and the widened range they span.
fn ticks(lo: f64, hi: f64) -> (Vec<f64>, f64, f64) {
    let (lo, hi) = if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    };
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).floor() * step;
    let last = (hi / step).ceil() * step;
    let n = ((last - first) / step).round() as usize;
    (
        (0..=n).map(|k| first + k as f64 * step).collect(),
        first,
        last,
    )
}

fn tick_label(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_cover_the_range_in_round_steps() {
        // span 0.857 / 6 = 0.14 per tick: rounded up to 0.2
        let (t, lo, hi) = ticks(0.013, 0.87);
        assert_eq!((lo, hi), (0.0, 1.0));
        assert_eq!(t.len(), 6);
        assert!((t[1] - 0.2).abs() < 1e-12);
        assert_eq!(tick_label(0.30000000000000004), "0.3");
        assert_eq!(tick_label(-0.0), "0");
    }
}
