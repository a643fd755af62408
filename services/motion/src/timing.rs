//! Loop timing accounting: fixed-size histograms (no allocation after construction) of the
//! servo's wake-up lateness and sample→command latency, plus missed periods and overruns.

/// 1 µs buckets up to 1.024 ms, then 64 µs buckets up to ~66 ms; beyond lands in the last.
const FINE_BUCKETS: usize = 1024;
const FINE_NS: u64 = 1_000;
const COARSE_BUCKETS: usize = 1024;
const COARSE_NS: u64 = 64_000;
const BUCKETS: usize = FINE_BUCKETS + COARSE_BUCKETS;

#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self { counts: Box::new([0; BUCKETS]), total: 0, max_ns: 0 }
    }
}

impl Histogram {
    pub fn record(&mut self, ns: u64) {
        let fine_limit = FINE_BUCKETS as u64 * FINE_NS;
        let bucket = if ns < fine_limit {
            (ns / FINE_NS) as usize
        } else {
            (FINE_BUCKETS + ((ns - fine_limit) / COARSE_NS) as usize).min(BUCKETS - 1)
        };
        self.counts[bucket] += 1;
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    pub fn count(&self) -> u64 {
        self.total
    }

    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// Upper edge of the bucket holding quantile `q` (0..1), capped at the maximum seen.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let upper = if i < FINE_BUCKETS {
                    (i as u64 + 1) * FINE_NS
                } else {
                    FINE_BUCKETS as u64 * FINE_NS + (i - FINE_BUCKETS + 1) as u64 * COARSE_NS
                };
                return upper.min(self.max_ns);
            }
        }
        self.max_ns
    }

    pub fn summary(&self) -> Percentiles {
        Percentiles {
            p50_ns: self.quantile_ns(0.5),
            p99_ns: self.quantile_ns(0.99),
            p999_ns: self.quantile_ns(0.999),
            max_ns: self.max_ns,
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Percentiles {
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub max_ns: u64,
}

/// Everything the servo loop measures about itself.
#[derive(Clone, Default)]
pub struct LoopTiming {
    /// From the sample's publication to motion waking up with it.
    pub wake_lateness: Histogram,
    /// From the sample's publication to the drive command being sent.
    pub latency: Histogram,
    /// Samples never answered in time: skipped sequence numbers, and (real-time clock) answers
    /// sent a period or more after the sample was published.
    pub missed_periods: u64,
    /// Periods whose own processing took longer than a period.
    pub overruns: u64,
}

impl LoopTiming {
    /// Accounts one answered sample. `skipped` samples were never seen.
    pub fn record(
        &mut self,
        published_ns: u64,
        woke_ns: u64,
        sent_ns: u64,
        period_ns: u64,
        skipped: u64,
        realtime: bool,
    ) {
        let lateness = woke_ns.saturating_sub(published_ns);
        let latency = sent_ns.saturating_sub(published_ns);
        self.wake_lateness.record(lateness);
        self.latency.record(latency);
        self.missed_periods += skipped;
        if realtime && latency >= period_ns {
            self.missed_periods += 1;
        }
        if sent_ns.saturating_sub(woke_ns) >= period_ns {
            self.overruns += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::default();
        for us in 1..=1000u64 {
            h.record(us * 1000 - 500);
        }
        assert_eq!(h.quantile_ns(0.5), 500_000);
        assert_eq!(h.quantile_ns(0.99), 990_000);
        assert_eq!(h.max_ns(), 999_500);
        h.record(20_000_000);
        assert_eq!(h.summary().max_ns, 20_000_000);
        assert!(h.quantile_ns(1.0) == 20_000_000);
    }

    #[test]
    fn late_answers_count_as_missed_in_real_time_only() {
        let mut t = LoopTiming::default();
        t.record(0, 10_000, 20_000, 1_000_000, 0, true);
        t.record(0, 900_000, 1_100_000, 1_000_000, 2, true);
        assert_eq!(t.missed_periods, 3);
        let mut lockstep = LoopTiming::default();
        lockstep.record(0, 900_000, 1_100_000, 1_000_000, 0, false);
        assert_eq!(lockstep.missed_periods, 0);
        assert_eq!(t.overruns, 0);
        t.record(0, 0, 1_500_000, 1_000_000, 0, true);
        assert_eq!(t.overruns, 1);
    }
}
