//! The progress line on stderr: a redrawn bar on a terminal, one plain line per log row otherwise.
use super::evaluate::EvalSummary;
use super::run_log::ProgressRow;
use std::io::{IsTerminal, Write};

pub fn show(row: &ProgressRow, total: u64, eval: Option<&EvalSummary>) {
    let frac = (row.step as f64 / total.max(1) as f64).min(1.0);
    let rate = row.throws_per_s.max(1e-9);
    let eta = (total.saturating_sub(row.step)) as f64 / rate;
    let eval = eval.map(|e| format!(" eval {:.3}", e.success_rate)).unwrap_or_default();
    let text = format!(
        "step {}/{} success {:.3}{eval} reward {:.3} {:.0} throws/s {:.0} upd/s eta {}",
        row.step, total, row.success_rate, row.mean_reward, row.throws_per_s, row.updates_per_s, hms(eta)
    );
    let mut err = std::io::stderr().lock();
    if err.is_terminal() {
        let filled = (frac * 24.0).round() as usize;
        let _ = write!(err, "\r[{}{}] {text}\x1b[K", "#".repeat(filled), "-".repeat(24 - filled));
        if row.step >= total {
            let _ = writeln!(err);
        }
    } else {
        let _ = writeln!(err, "{text}");
    }
}

pub fn hms(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}
