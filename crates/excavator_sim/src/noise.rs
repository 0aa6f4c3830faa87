//! Owns the random inputs: the process disturbance on the joint angles and rates (white noise of the configured
//! power spectral densities, integrated as Wiener increments) and the sensor noise on the measured joint angles.
//! Both come from ChaCha8 generators seeded from the run's seed, on separate streams, so a run is a pure function
//! of (configuration, seed): bit-identical whatever the thread count, and the measurement rate does not change the
//! disturbance sequence.

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::Noise as NoiseConfig;

/// Seeded noise source of one run.
#[derive(Debug, Clone)]
pub struct NoiseSource {
    enabled: bool,
    /// sqrt(psd) per state (q1, qd1, q2, qd2, q3, qd3).
    sqrt_psd: [f64; 6],
    /// Sensor standard deviation per joint, rad.
    meas_std: [f64; 3],
    process: ChaCha8Rng,
    measurement: ChaCha8Rng,
}

impl NoiseSource {
    pub fn new(cfg: &NoiseConfig, seed: u64) -> Self {
        let mut s = NoiseSource {
            enabled: cfg.enabled,
            sqrt_psd: cfg.process_psd.map(f64::sqrt),
            meas_std: cfg.measurement_variance.map(f64::sqrt),
            process: ChaCha8Rng::seed_from_u64(seed),
            measurement: ChaCha8Rng::seed_from_u64(seed),
        };
        s.reseed(seed);
        s
    }

    /// Restart both streams from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.process = ChaCha8Rng::seed_from_u64(seed);
        self.process.set_stream(1);
        self.measurement = ChaCha8Rng::seed_from_u64(seed);
        self.measurement.set_stream(2);
    }

    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// True if any process disturbance is configured.
    pub fn has_process(&self) -> bool {
        self.enabled && self.sqrt_psd.iter().any(|&s| s > 0.0)
    }

    /// Wiener increments over `dt`: (dq, dqd).
    pub fn process_increment(&mut self, dt: f64) -> ([f64; 3], [f64; 3]) {
        let mut dq = [0.0; 3];
        let mut dqd = [0.0; 3];
        if !self.has_process() {
            return (dq, dqd);
        }
        let sdt = dt.sqrt();
        for i in 0..3 {
            let a: f64 = StandardNormal.sample(&mut self.process);
            let b: f64 = StandardNormal.sample(&mut self.process);
            dq[i] = self.sqrt_psd[2 * i] * sdt * a;
            dqd[i] = self.sqrt_psd[2 * i + 1] * sdt * b;
        }
        (dq, dqd)
    }

    /// Noisy sample of the joint angles.
    pub fn measure(&mut self, q: &[f64; 3]) -> [f64; 3] {
        if !self.enabled {
            return *q;
        }
        let mut y = *q;
        for i in 0..3 {
            let n: f64 = StandardNormal.sample(&mut self.measurement);
            y[i] += self.meas_std[i] * n;
        }
        y
    }
}
