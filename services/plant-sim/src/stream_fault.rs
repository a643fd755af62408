//! Sensor-stream fault injection: turns each period's true sample into what a faulty sensor
//! chain would send (none, one or two samples), inside a window of plant time. Pure logic,
//! so each fault's shape is tested here and its detection downstream.

use cell_shared::config::{CellConfig, StreamFault};
use cell_shared::messages::SensorSample;

/// How far a `future`/`past` time stamp is off.
const TIME_SKEW_NS: u64 = 1_000_000_000;

pub struct StreamFaultInjector {
    kind: StreamFault,
    start_ns: u64,
    end_ns: u64,
    previous: Option<SensorSample>,
    frozen_probe_m: Option<f64>,
}

impl StreamFaultInjector {
    pub fn new(config: &CellConfig) -> Self {
        let p = &config.plant;
        let start_ns = (p.stream_fault_after_s * 1e9) as u64;
        Self {
            kind: p.stream_fault,
            start_ns,
            end_ns: start_ns.saturating_add((p.stream_fault_duration_s * 1e9) as u64),
            previous: None,
            frozen_probe_m: None,
        }
    }

    /// Writes the samples to publish for `sample` into `out`; returns how many (1 or 2). The
    /// first one is always the sample the plant waits to see answered.
    pub fn apply(&mut self, sample: SensorSample, out: &mut [SensorSample; 2]) -> usize {
        let previous = self.previous.replace(sample);
        let active = self.kind != StreamFault::None && (self.start_ns..self.end_ns).contains(&sample.time_ns);
        out[0] = sample;
        if !active {
            self.frozen_probe_m = None;
            return 1;
        }
        match self.kind {
            StreamFault::None => 1,
            StreamFault::EncoderDropout => {
                out[0].slide_encoder_counts = 0;
                out[0].table_encoder_counts = 0;
                1
            }
            StreamFault::FrozenProbe => {
                out[0].probe_runout_m = *self.frozen_probe_m.get_or_insert(sample.probe_runout_m);
                1
            }
            StreamFault::Duplicate => {
                out[1] = sample;
                2
            }
            StreamFault::OutOfOrder => match previous {
                Some(p) => {
                    out[1] = p;
                    2
                }
                None => 1,
            },
            StreamFault::Future => {
                out[0].time_ns = sample.time_ns + TIME_SKEW_NS;
                1
            }
            StreamFault::Past => {
                out[0].time_ns = sample.time_ns.saturating_sub(TIME_SKEW_NS);
                1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn injector(kind: StreamFault) -> StreamFaultInjector {
        let mut c = CellConfig::default();
        c.plant.stream_fault = kind;
        c.plant.stream_fault_after_s = 0.002;
        c.plant.stream_fault_duration_s = 0.002;
        StreamFaultInjector::new(&c)
    }

    fn sample(n: u64) -> SensorSample {
        SensorSample {
            sequence: n,
            time_ns: n * 1_000_000,
            slide_encoder_counts: -2_000_000 + n as i64,
            table_encoder_counts: 100 * n as i64,
            probe_runout_m: 1e-6 * n as f64,
            ..Default::default()
        }
    }

    /// Samples 0..6 (1 ms apart) through the injector: what is published.
    fn stream(kind: StreamFault) -> Vec<SensorSample> {
        let mut i = injector(kind);
        let mut out = [SensorSample::default(); 2];
        (0..6)
            .flat_map(|n| {
                let k = i.apply(sample(n), &mut out);
                out[..k].to_vec()
            })
            .collect()
    }

    #[test]
    fn faults_act_only_inside_their_window() {
        // Window [2 ms, 4 ms): samples 2 and 3.
        let s = stream(StreamFault::EncoderDropout);
        let dropped: Vec<u64> =
            s.iter().filter(|x| x.slide_encoder_counts == 0).map(|x| x.sequence).collect();
        assert_eq!(dropped, vec![2, 3]);
        let clean = stream(StreamFault::None);
        assert_eq!(clean.iter().map(|x| x.sequence).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4, 5]);
        assert!(clean.iter().all(|x| x.slide_encoder_counts != 0 && x.time_ns == x.sequence * 1_000_000));
    }

    #[test]
    fn each_fault_has_its_shape() {
        let probe: Vec<f64> =
            stream(StreamFault::FrozenProbe).iter().map(|x| x.probe_runout_m * 1e6).collect();
        assert_eq!(probe.iter().map(|p| p.round() as i32).collect::<Vec<_>>(), vec![0, 1, 2, 2, 4, 5]);
        assert_eq!(probe[3], probe[2], "frozen: the very same reading");
        let seq = |k| stream(k).iter().map(|x| x.sequence).collect::<Vec<_>>();
        assert_eq!(seq(StreamFault::Duplicate), vec![0, 1, 2, 2, 3, 3, 4, 5]);
        assert_eq!(seq(StreamFault::OutOfOrder), vec![0, 1, 2, 1, 3, 2, 4, 5]);
        let t: Vec<u64> = stream(StreamFault::Future).iter().map(|x| x.time_ns / 1_000_000).collect();
        assert_eq!(t, vec![0, 1, 1002, 1003, 4, 5]);
        let t: Vec<u64> = stream(StreamFault::Past).iter().map(|x| x.time_ns).collect();
        assert_eq!(t, vec![0, 1_000_000, 0, 0, 4_000_000, 5_000_000]);
    }
}
