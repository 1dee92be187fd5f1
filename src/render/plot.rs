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

/// The plot area and its data ranges (widened to whole ticks): maps data to pixels.
struct Axes {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    /// Plot area width and height in pixels.
    pw: f32,
    ph: f32,
}

impl Axes {
    fn to_px(&self, x: f64, y: f64) -> (f32, f32) {
        (
            LEFT + ((x - self.x0) / (self.x1 - self.x0)) as f32 * self.pw,
            TOP + self.ph - ((y - self.y0) / (self.y1 - self.y0)) as f32 * self.ph,
        )
    }
}

/// Text, ticks and the frame around the plot area.
fn ink() -> Color {
    Color::from_rgba8(30, 30, 30, 255)
}

impl LinePlot {
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut pixmap = Pixmap::new(W, H).context("plot size")?;
        pixmap.fill(Color::WHITE);
        let (x0, x1, y0, y1) = self.data_range();
        let (xt, x0, x1) = ticks(x0, x1);
        let (yt, y0, y1) = ticks(y0, y1);
        let (pw, ph) = (W as f32 - LEFT - RIGHT, H as f32 - TOP - BOTTOM);
        let axes = Axes {
            x0,
            x1,
            y0,
            y1,
            pw,
            ph,
        };
        draw_grid(&mut pixmap, &axes, &xt, &yt);
        self.draw_series(&mut pixmap, &axes);
        self.draw_titles(&mut pixmap, &axes);
        self.draw_legend(&mut pixmap);
        pixmap
            .save_png(path)
            .with_context(|| format!("cannot write {}", path.display()))
    }

    /// The finite points' (x min, x max, y min, y max); the unit square if there are none.
    fn data_range(&self) -> (f64, f64, f64, f64) {
        let points = self.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        (x0, x1, y0, y1)
    }

    /// One polyline per series through its finite points.
    fn draw_series(&self, pixmap: &mut Pixmap, axes: &Axes) {
        for s in &self.series {
            let px: Vec<(f32, f32)> = s
                .points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| axes.to_px(x, y))
                .collect();
            let [r, g, b] = s.colour;
            line(pixmap, &px, Color::from_rgba8(r, g, b, 255), 2.0, s.dashed);
        }
    }

    /// The title above the plot and the axis labels.
    fn draw_titles(&self, pixmap: &mut Pixmap, axes: &Axes) {
        draw_text(pixmap, LEFT, 12.0, 2.0, &self.title, ink());
        let xl = &self.x_label;
        draw_text(
            pixmap,
            LEFT + 0.5 * (axes.pw - text_width(xl, 1.0)),
            H as f32 - 20.0,
            1.0,
            xl,
            ink(),
        );
        draw_text(pixmap, 4.0, TOP - 14.0, 1.0, &self.y_label, ink());
    }

    /// The legend, top left inside the axes: a line sample and the label per series.
    fn draw_legend(&self, pixmap: &mut Pixmap) {
        for (k, s) in self.series.iter().enumerate() {
            let y = TOP + 12.0 + 14.0 * k as f32;
            let [r, g, b] = s.colour;
            line(
                pixmap,
                &[(LEFT + 10.0, y + 4.0), (LEFT + 34.0, y + 4.0)],
                Color::from_rgba8(r, g, b, 255),
                2.0,
                s.dashed,
            );
            draw_text(pixmap, LEFT + 40.0, y, 1.0, &s.label, ink());
        }
    }
}

/// Grid lines with their tick labels at ticks `xt` and `yt`, and the frame around the plot area.
fn draw_grid(pixmap: &mut Pixmap, axes: &Axes, xt: &[f64], yt: &[f64]) {
    let (pw, ph) = (axes.pw, axes.ph);
    let grid = Color::from_rgba8(225, 225, 225, 255);
    for &x in xt {
        let (px, _) = axes.to_px(x, axes.y0);
        line(pixmap, &[(px, TOP), (px, TOP + ph)], grid, 1.0, false);
        let s = tick_label(x);
        draw_text(
            pixmap,
            px - 0.5 * text_width(&s, 1.0),
            TOP + ph + 6.0,
            1.0,
            &s,
            ink(),
        );
    }
    for &y in yt {
        let (_, py) = axes.to_px(axes.x0, y);
        line(pixmap, &[(LEFT, py), (LEFT + pw, py)], grid, 1.0, false);
        let s = tick_label(y);
        draw_text(
            pixmap,
            LEFT - 6.0 - text_width(&s, 1.0),
            py - 4.0,
            1.0,
            &s,
            ink(),
        );
    }
    let frame = [
        (LEFT, TOP),
        (LEFT + pw, TOP),
        (LEFT + pw, TOP + ph),
        (LEFT, TOP + ph),
        (LEFT, TOP),
    ];
    line(pixmap, &frame, ink(), 1.0, false);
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
