//! A small seeded random source for the experiments' draws (independent of the plant's own).

pub struct Lcg(u64);

impl Lcg {
    /// Neighbouring seeds give unrelated streams: the seed is mixed first (SplitMix64's
    /// finaliser), or an LCG's first outputs would follow the seed almost linearly.
    pub fn new(seed: u64) -> Self {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Self(z ^ (z >> 31))
    }

    /// Uniform in (0, 1].
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    pub fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (core::f64::consts::TAU * self.uniform()).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbouring_seeds_draw_unrelated_numbers() {
        let first: Vec<f64> = (1..=200).map(|seed| Lcg::new(seed).uniform()).collect();
        // Consecutive seeds' first draws: uncorrelated (|r| small), spread over (0, 1].
        let pairs: Vec<(f64, f64)> = first.windows(2).map(|w| (w[0] - 0.5, w[1] - 0.5)).collect();
        let r = pairs.iter().map(|(a, b)| a * b).sum::<f64>()
            / pairs.iter().map(|(a, _)| a * a).sum::<f64>().sqrt()
            / pairs.iter().map(|(_, b)| b * b).sum::<f64>().sqrt();
        assert!(r.abs() < 0.2, "correlation {r}");
        assert!(first.iter().any(|&u| u < 0.1) && first.iter().any(|&u| u > 0.9));
    }
}
