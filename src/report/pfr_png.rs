//! A PFR heatmap like the paper's Fig. 3: red attraction, blue repulsion, white zero, with the
//! basket's and the obstacles' outlines. Seen from above with the robot below the picture: x
//! (forward) runs up, y (left) runs left.
use super::canvas::Canvas;
use crate::config::SceneConfig;
use crate::task::scene::Scene;
use anyhow::Result;
use std::path::Path;

/// Pixels per metre of the placement region: the picture keeps the region's aspect ratio.
const PX_PER_M: f64 = 600.0;

fn colour(v: f64, scale: f64) -> [u8; 3] {
    let t = (v / scale).clamp(-1.0, 1.0);
    let mix = |a: f64, b: f64, w: f64| (a + (b - a) * w).round() as u8;
    if t >= 0.0 {
        [mix(255.0, 200.0, t), mix(255.0, 30.0, t), mix(255.0, 30.0, t)]
    } else {
        [mix(255.0, 30.0, -t), mix(255.0, 60.0, -t), mix(255.0, 200.0, -t)]
    }
}

pub fn write_pfr_png(field: &[Vec<f64>], scene_cfg: &SceneConfig, scene: &Scene, path: &Path) -> Result<()> {
    let m = field.len();
    let (x0, x1) = (scene_cfg.region_x[0], scene_cfg.region_x[1]);
    let (y0, y1) = (scene_cfg.region_y[0], scene_cfg.region_y[1]);
    let (w, h) = (((y1 - y0) * PX_PER_M).round() as usize, ((x1 - x0) * PX_PER_M).round() as usize);
    let scale = field.iter().flatten().fold(0.0f64, |a, &v| a.max(v.abs())).max(1e-9);
    let mut img = vec![0u8; w * h * 3];
    // Pixel (px, py): py = 0 is the far edge (largest x), px = 0 the leftmost (largest y).
    for py in 0..h {
        for px in 0..w {
            let row = m - 1 - (py * m / h).min(m - 1);
            let col = m - 1 - (px * m / w).min(m - 1);
            let c = colour(field[row][col], scale);
            img[(py * w + px) * 3..(py * w + px) * 3 + 3].copy_from_slice(&c);
        }
    }
    let to_px = |x: f64, y: f64| -> (f64, f64) { ((y1 - y) / (y1 - y0) * w as f64, (x1 - x) / (x1 - x0) * h as f64) };
    let mut rect = |cx: f64, cy: f64, hx: f64, hy: f64, c: [u8; 3]| {
        let (pa, pb) = (to_px(cx + hx, cy + hy), to_px(cx - hx, cy - hy));
        let (l, r) = (pa.0.min(pb.0), pa.0.max(pb.0));
        let (t, b) = (pa.1.min(pb.1), pa.1.max(pb.1));
        for py in 0..h {
            for px in 0..w {
                let (fx, fy) = (px as f64 + 0.5, py as f64 + 0.5);
                let inside = fx >= l - 1.5 && fx <= r + 1.5 && fy >= t - 1.5 && fy <= b + 1.5;
                let interior = fx > l + 1.5 && fx < r - 1.5 && fy > t + 1.5 && fy < b - 1.5;
                if inside && !interior {
                    img[(py * w + px) * 3..(py * w + px) * 3 + 3].copy_from_slice(&c);
                }
            }
        }
    };
    let inner = scene.basket_inner_half();
    rect(scene.basket[0], scene.basket[1], inner[0], inner[1], [40, 40, 40]);
    for o in &scene.obstacles {
        rect(o.centre[0], o.centre[1], o.half_size[0], o.half_size[1], [0, 0, 90]);
    }
    framed(&img, w, h, m, scene, scene_cfg).save_png(path)
}

const MARGIN_LEFT: i64 = 70;
const MARGIN_TOP: i64 = 64;
const MARGIN_RIGHT: i64 = 20;
const MARGIN_BOTTOM: i64 = 56;
const INK: [u8; 3] = [30, 30, 30];

/// The field's picture with a title, both axes in metres of the robot's frame, and a legend.
fn framed(img: &[u8], w: usize, h: usize, m: usize, scene: &Scene, cfg: &SceneConfig) -> Canvas {
    let mut c = Canvas::new(w + (MARGIN_LEFT + MARGIN_RIGHT) as usize, h + (MARGIN_TOP + MARGIN_BOTTOM) as usize, [255, 255, 255]);
    for py in 0..h {
        for px in 0..w {
            let k = (py * w + px) * 3;
            c.set(MARGIN_LEFT + px as i64, MARGIN_TOP + py as i64, [img[k], img[k + 1], img[k + 2]]);
        }
    }
    let title = format!("PFR, {m}×{m} grid, {} obstacles", scene.obstacles.len());
    c.text(MARGIN_LEFT, 8, &title, 2, INK);
    let legend = [("attraction", [200u8, 30, 30]), ("repulsion", [30, 60, 200]), ("basket", [40, 40, 40]), ("obstacle", [0, 0, 90])];
    let mut lx = MARGIN_LEFT;
    for (name, colour) in legend {
        c.fill_rect(lx, 36, lx + 12, 46, colour);
        c.text(lx + 16, 37, name, 1, INK);
        lx += 28 + Canvas::text_width(name, 1);
    }
    // Ticks every 0.4 m: y (left) runs right to left along the bottom, x (forward) up the side.
    let bottom = MARGIN_TOP + h as i64;
    let ticks = |lo: f64, hi: f64| (0..).map(move |k| (lo / 0.4).ceil() * 0.4 + 0.4 * k as f64).take_while(move |v| *v <= hi + 1e-9);
    for y in ticks(cfg.region_y[0], cfg.region_y[1]) {
        let px = MARGIN_LEFT + ((cfg.region_y[1] - y) / (cfg.region_y[1] - cfg.region_y[0]) * w as f64) as i64;
        c.fill_rect(px, bottom, px, bottom + 5, INK);
        let label = format!("{y:.1}");
        c.text(px - Canvas::text_width(&label, 1) / 2, bottom + 9, &label, 1, INK);
    }
    for x in ticks(cfg.region_x[0], cfg.region_x[1]) {
        let py = MARGIN_TOP + ((cfg.region_x[1] - x) / (cfg.region_x[1] - cfg.region_x[0]) * h as f64) as i64;
        c.fill_rect(MARGIN_LEFT - 5, py, MARGIN_LEFT, py, INK);
        let label = format!("{x:.1}");
        c.text(MARGIN_LEFT - 9 - Canvas::text_width(&label, 1), py - 3, &label, 1, INK);
    }
    let y_label = "y (left of the robot), m";
    c.text(MARGIN_LEFT + (w as i64 - Canvas::text_width(y_label, 2)) / 2, bottom + 24, y_label, 2, INK);
    let x_label = "x (forward), m";
    c.text_up(10, MARGIN_TOP + (h as i64 + Canvas::text_width(x_label, 2)) / 2, x_label, 2, INK);
        c
}
