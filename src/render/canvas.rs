//! Drawing on a picture: the orthographic camera fitted to a run's bounds, shaded particle
//! disks, the speed colour scale and its bar.

use glam::DVec3;
use tiny_skia::{
    Color, FillRule, GradientStop, Paint, Path, PathBuilder, Pixmap, Point, RadialGradient, Rect,
    SpreadMode, Transform,
};

use super::text::{draw_text, text_width};
use super::View;

/// Picture size and colour-bar room, in pixels.
pub(super) const WIDTH: u32 = 960;
pub(super) const BAR_ROOM: f32 = 130.0;
pub(super) const MARGIN: f32 = 24.0;

/// Orthographic projection onto the image plane, fitted to the scene bounds.
pub(super) struct Camera {
    pub(super) right: DVec3,
    pub(super) up: DVec3,
    pub(super) dir: DVec3,
    /// Pixels per metre.
    pub(super) scale: f64,
    /// Projected (right, up) of the image's left and top edges.
    pub(super) left: f64,
    pub(super) top: f64,
    pub(super) width: u32,
    pub(super) height: u32,
}

impl Camera {
    pub(super) fn fit((lo, hi): (DVec3, DVec3), view: View) -> Camera {
        let (right, up, dir) = view.basis();
        let mut u = (f64::MAX, f64::MIN);
        let mut v = (f64::MAX, f64::MIN);
        for c in 0..8 {
            let p = DVec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            );
            u = (u.0.min(p.dot(right)), u.1.max(p.dot(right)));
            v = (v.0.min(p.dot(up)), v.1.max(p.dot(up)));
        }
        let span_u = (u.1 - u.0).max(1e-6);
        let span_v = (v.1 - v.0).max(1e-6);
        let room = WIDTH as f64 - BAR_ROOM as f64 - 2.0 * MARGIN as f64;
        let scale = room / span_u;
        // top margin also holds the time label
        let height = ((span_v * scale) + 3.0 * MARGIN as f64).clamp(240.0, 1400.0) as u32;
        let scale = scale.min((height as f64 - 3.0 * MARGIN as f64) / span_v);
        Camera {
            right,
            up,
            dir,
            scale,
            left: u.0 - MARGIN as f64 / scale,
            top: v.1 + 2.0 * MARGIN as f64 / scale,
            width: WIDTH,
            height,
        }
    }

    pub(super) fn project(&self, p: DVec3) -> (f32, f32) {
        (
            ((p.dot(self.right) - self.left) * self.scale) as f32,
            ((self.top - p.dot(self.up)) * self.scale) as f32,
        )
    }

    /// Larger is farther from the viewer.
    pub(super) fn depth(&self, p: DVec3) -> f64 {
        p.dot(self.dir)
    }
}

/// The closed outline of a triangle whose corners are projected to `(x, y)` pixels; None when
/// it has no area.
pub(super) fn triangle_path(corners: [(f32, f32); 3]) -> Option<Path> {
    let mut pb = PathBuilder::new();
    pb.move_to(corners[0].0, corners[0].1);
    pb.line_to(corners[1].0, corners[1].1);
    pb.line_to(corners[2].0, corners[2].1);
    pb.close();
    pb.finish()
}

pub(super) fn solid(color: Color) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = true;
    paint
}

/// A disk lit from the upper left: a radial gradient from a light spot to a darker rim.
pub(super) fn draw_disk(pixmap: &mut Pixmap, x: f32, y: f32, r: f32, rgb: [f32; 3]) {
    let Some(path) = PathBuilder::from_circle(x, y, r) else {
        return;
    };
    let tone = |f: f32, towards: f32| {
        let c = rgb.map(|c| c + (towards - c) * f);
        Color::from_rgba(c[0], c[1], c[2], 1.0).unwrap_or(Color::BLACK)
    };
    let shader = RadialGradient::new(
        Point::from_xy(x - 0.35 * r, y - 0.35 * r),
        0.0,
        Point::from_xy(x, y),
        r,
        vec![
            GradientStop::new(0.0, tone(0.55, 1.0)),
            GradientStop::new(0.6, tone(0.0, 0.0)),
            GradientStop::new(1.0, tone(0.35, 0.0)),
        ],
        SpreadMode::Pad,
        Transform::identity(),
    );
    let mut paint = solid(tone(0.0, 0.0));
    if let Some(s) = shader {
        paint.shader = s;
    }
    fill(pixmap, &path, &paint);
}

/// Fills `path` with `paint`, untransformed, unclipped.
pub(super) fn fill(pixmap: &mut Pixmap, path: &Path, paint: &Paint) {
    pixmap.fill_path(path, paint, FillRule::Winding, Transform::identity(), None);
}

/// Viridis-like colour map (five stops of matplotlib's viridis, linearly interpolated), for
/// `f` in [0, 1] (clamped).
pub fn speed_colour(f: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.231, 0.322, 0.545],
        [0.129, 0.569, 0.549],
        [0.369, 0.788, 0.384],
        [0.993, 0.906, 0.144],
    ];
    let x = f.clamp(0.0, 1.0) * 4.0;
    let k = (x.floor() as usize).min(3);
    let t = x - k as f32;
    std::array::from_fn(|c| STOPS[k][c] + (STOPS[k + 1][c] - STOPS[k][c]) * t)
}

pub(super) fn draw_colour_bar(pixmap: &mut Pixmap, max_speed: f32, ink: Color) {
    let (w, h) = (pixmap.width() as f32, pixmap.height() as f32);
    let x = w - BAR_ROOM + 20.0;
    let (top, bottom) = (2.5 * MARGIN, h - MARGIN);
    let steps = 64;
    for s in 0..steps {
        let f0 = s as f32 / steps as f32;
        let y = bottom - (bottom - top) * (f0 + 1.0 / steps as f32);
        let c = speed_colour(f0 + 0.5 / steps as f32);
        let paint = solid(Color::from_rgba(c[0], c[1], c[2], 1.0).unwrap_or(Color::BLACK));
        if let Some(r) = Rect::from_xywh(x, y, 18.0, (bottom - top) / steps as f32 + 0.5) {
            pixmap.fill_rect(r, &paint, Transform::identity(), None);
        }
    }
    draw_text(pixmap, x - 4.0, top - 30.0, 1.0, "speed m/s", ink);
    let top_label = format!("{max_speed:.2}");
    draw_text(pixmap, x + 24.0, top - 4.0, 1.0, &top_label, ink);
    draw_text(pixmap, x + 24.0, bottom - 8.0, 1.0, "0", ink);
    let mid = format!("{:.2}", 0.5 * max_speed);
    draw_text(pixmap, x + 24.0, 0.5 * (top + bottom) - 4.0, 1.0, &mid, ink);
    debug_assert!(text_width(&top_label, 1.0) < BAR_ROOM - 44.0);
}
