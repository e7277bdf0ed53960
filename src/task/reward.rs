//! The reward of the paper's section "Reward", computed at the end of the episode.

/// ρ = 0.9·e^(−100·d_g²) + 0.1·e^(−2·d_g²): a sharp peak at the basket plus a gentle slope.
pub fn rho(d_g: f64) -> f64 {
    0.9 * (-100.0 * d_g * d_g).exp() + 0.1 * (-2.0 * d_g * d_g).exp()
}

/// σ = 1 − e^(−10·d_r²): penalises throws that end farther from the basket than they started.
pub fn sigma(d_r: f64) -> f64 {
    1.0 - (-10.0 * d_r * d_r).exp()
}

/// d_r = max(0, d_g,end − d_g,start).
pub fn d_r(d_g_end: f64, d_g_start: f64) -> f64 {
    (d_g_end - d_g_start).max(0.0)
}

/// r = 0 on any obstacle collision (even if the object then lands), 1 on a safe landing,
/// ρ − σ otherwise.
pub fn reward(collision: bool, landed: bool, d_g_end: f64, d_g_start: f64) -> f64 {
    if collision {
        0.0
    } else if landed {
        1.0
    } else {
        rho(d_g_end) - sigma(d_r(d_g_end, d_g_start))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_points() {
        // d_g = 0.1: 0.9·e^-1 + 0.1·e^-0.02 = 0.331091 + 0.098020 = 0.429111; closer than at start, σ = 0.
        assert!((reward(false, false, 0.1, 2.0) - 0.429_111).abs() < 1e-6);
        // d_g = 0.5 from start 0.3: ρ = 0.9·e^-25 + 0.1·e^-0.5 = 0.060653; d_r = 0.2, σ = 1 − e^-0.4 = 0.329680.
        assert!((reward(false, false, 0.5, 0.3) - (0.060_653 - 0.329_680)).abs() < 1e-6);
        // d_g = 0: ρ = 1.
        assert!((rho(0.0) - 1.0).abs() < 1e-12);
        assert_eq!(reward(false, true, 0.05, 2.0), 1.0);
        // A collision zeroes the reward even when the object lands.
        assert_eq!(reward(true, true, 0.0, 2.0), 0.0);
        assert_eq!(d_r(1.0, 1.5), 0.0);
    }
}
