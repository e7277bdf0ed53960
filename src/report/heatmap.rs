//! Table I as a picture: one square per entry, ours minus the paper's success, blue where we are
//! below the paper and orange where above (full colour at ±0.3), grey where either is missing.
use super::canvas::{Canvas, Rgb};
use crate::experiments::table1::{ALGORITHMS, COUNTS, OBJECTS, REPRS, Table1};
use anyhow::Result;
use std::path::Path;

const CELL_W: i64 = 64;
const CELL_H: i64 = 30;
const LEFT: i64 = 104;
const TOP: i64 = 86;
const FULL: f64 = 0.3;

fn colour(diff: Option<f64>) -> Rgb {
    let Some(d) = diff else { return [205, 205, 205] };
    let a = (d.abs() / FULL).min(1.0);
    let mix = |full: Rgb| -> Rgb { std::array::from_fn(|i| (255.0 - a * (255.0 - full[i] as f64)).round() as u8) };
    if d < 0.0 { mix([40, 90, 200]) } else { mix([235, 130, 20]) }
}

pub fn write_table1_png(t: &Table1, path: &Path) -> Result<()> {
    let cols = (OBJECTS.len() * REPRS.len()) as i64;
    let rows = (ALGORITHMS.len() * COUNTS.len()) as i64;
    let mut c = Canvas::new((LEFT + cols * CELL_W + 20) as usize, (TOP + rows * CELL_H + 40) as usize, [255, 255, 255]);
    let ink = [20, 20, 20];
    c.text(10, 10, "Table I: ours minus the paper", 2, ink);
    c.text(10, 28, "rows: algorithm, obstacles K; columns: test object, representation (trained on milk)", 1, ink);
    c.text(10, 40, "blue: below the paper, orange: above (full colour at ±0.3), grey: missing", 1, ink);
    for (j, object) in OBJECTS.iter().enumerate() {
        for (r, repr) in REPRS.iter().enumerate() {
            let x = LEFT + (j * REPRS.len() + r) as i64 * CELL_W + 4;
            c.text(x, TOP - 34, &object.replace('_', " "), 1, ink);
            c.text(x, TOP - 20, &repr.to_uppercase(), 2, ink);
        }
    }
    for (a, algo) in ALGORITHMS.iter().enumerate() {
        for (i, k) in COUNTS.iter().enumerate() {
            let row = (a * COUNTS.len() + i) as i64;
            let y = TOP + row * CELL_H;
            c.text(8, y + 8, &format!("{} K={k}", algo.to_uppercase()), 2, ink);
            for (j, object) in OBJECTS.iter().enumerate() {
                for (r, repr) in REPRS.iter().enumerate() {
                    let x = LEFT + (j * REPRS.len() + r) as i64 * CELL_W;
                    let d = t.entry(algo, *k, object, repr).and_then(|e| e.diff());
                    c.fill_rect(x + 1, y + 1, x + CELL_W - 2, y + CELL_H - 2, colour(d));
                    if let Some(d) = d {
                        let text = format!("{d:.2}");
                        let on_dark = d.abs() > 0.6 * FULL;
                        c.text(x + (CELL_W - Canvas::text_width(&text, 2)) / 2, y + 8, &text, 2, if on_dark { [255, 255, 255] } else { ink });
                    }
                }
            }
        }
        let y = TOP + ((a + 1) * COUNTS.len()) as i64 * CELL_H;
        c.fill_rect(LEFT, y - 1, LEFT + cols * CELL_W, y, ink);
    }
    c.save_png(path)
}
