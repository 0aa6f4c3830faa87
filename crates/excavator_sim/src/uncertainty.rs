//! Owns the sampling of a Monte Carlo study: run `index` of a study of seed `seed` draws its noise seed, its soil
//! and its machine from the configuration's `[uncertainty]` spreads and from `(seed, index)` alone, on a ChaCha8
//! stream of its own (as `noise.rs` does for the noise), so a run is the same whatever the thread count, the
//! executor or the chunking of a study. Every variate is drawn whether or not its spread is given, in a fixed
//! order, so giving one spread does not change the others' draws; the soil along the path (random field and
//! stones, whose number varies) comes last from a generator of its own.
//!
//! What a draw changes: `soil.paper.k_c` (log-normal about the nominal, mean preserved), `soil.paper.psi`
//! (uniform), `soil.fee.preset` (uniform over the listed soils), the bucket's mass by a payload (a point mass at
//! its centre of mass, so its centre and inertia about it stay), each link's mass and inertia (one factor),
//! each valve cylinder's viscous and Coulomb friction (one factor), `hydraulics.bulk_modulus` (uniform) and each
//! valve's flow gain; `timing.sensor_delay` and `timing.actuator_delay` (uniform, rounded to a whole physics
//! step); a factor on the soil force along x (a log-normal field of exponential correlation, times the stones); and
//! which measurements arrive a controller sample late (`runner::LateMeasurements`, from a seed of the run's
//! stream). The controller's design is not redrawn: it is the nominal one unless a study redesigns it.

use std::sync::Arc;

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1, StandardNormal, StandardUniform};
use rayon::prelude::*;

use crate::config::{Config, FEE_SOIL_NAMES};
use crate::controller::ControllerSpec;
use crate::error::{Result, SimError};
use crate::runner::{run, LateMeasurements, RunOptions, RunResult};
use crate::soil::Terrain;
use crate::stall::{self, Stall};
use crate::trajectory::Reference;

/// Tells the study's generator apart from every other use of a seed (the noise seeds its own from the run's).
const DOMAIN: &[u8; 24] = b"excavator uncertainty v1";

/// A drawn value, for the study's table.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Number(f64),
    Text(String),
}

/// One run's draw.
#[derive(Debug, Clone)]
pub struct Draw {
    /// The run's configuration: the nominal one with the drawn soil and machine.
    pub config: Config,
    /// Seed of the run's process and sensor noise.
    pub noise_seed: u64,
    /// Factor on the soil force at each terrain node, if the soil varies along the path.
    pub strength: Option<Vec<f64>>,
    /// The measurements that arrive a sample late, if the sensor delay varies by a sample.
    pub late: Option<LateMeasurements>,
    /// What was drawn, by name (dotted configuration keys where the draw sets one), in a fixed order.
    pub values: Vec<(String, Value)>,
}

fn generator(seed: u64, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..].copy_from_slice(DOMAIN);
    let mut rng = ChaCha8Rng::from_seed(key);
    rng.set_stream(index);
    rng
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    StandardUniform.sample(rng)
}

fn within(range: [f64; 2], u: f64) -> f64 {
    range[0] + (range[1] - range[0]) * u
}

/// A factor of mean 1 and coefficient of variation `cov` (log-normal) from a standard normal `z`.
fn lognormal_factor(cov: f64, z: f64) -> f64 {
    let s = (1.0 + cov * cov).ln().sqrt();
    (s * z - 0.5 * s * s).exp()
}

const JOINTS: [&str; 3] = ["boom", "stick", "bucket"];

/// Run `index` of the study of seed `seed` on `cfg`. Without an `[uncertainty]` section only the noise seed is
/// drawn.
pub fn draw(cfg: &Config, seed: u64, index: u64) -> Result<Draw> {
    let mut rng = generator(seed, index);
    let noise_seed = rng.next_u64();
    let spread = cfg.uncertainty.clone().unwrap_or_default();
    let (s, m) = (&spread.soil, &spread.machine);
    let mut out = cfg.clone();
    let mut values = Vec::new();
    let mut put = |name: String, v: f64| values.push((name, Value::Number(v)));

    let z_kc: f64 = StandardNormal.sample(&mut rng);
    let u_psi = uniform(&mut rng);
    let u_fee = uniform(&mut rng);
    let u_payload = uniform(&mut rng);
    let u_links = [(); 3].map(|_| uniform(&mut rng));
    let u_friction = [(); 3].map(|_| uniform(&mut rng));
    let u_bulk = uniform(&mut rng);
    let u_flow = [(); 3].map(|_| uniform(&mut rng));
    let field_seed = rng.next_u64();
    let u_sensor = uniform(&mut rng);
    let u_actuator = uniform(&mut rng);
    let late_seed = rng.next_u64();

    if let Some(cov) = s.k_c_cov {
        out.soil.paper.k_c *= lognormal_factor(cov, z_kc);
        put("soil.paper.k_c".into(), out.soil.paper.k_c);
    }
    if let Some(range) = s.psi {
        out.soil.paper.psi = within(range, u_psi);
        put("soil.paper.psi".into(), out.soil.paper.psi);
    }
    let mut fee_preset = None;
    if let (Some(names), Some(fee)) = (&s.fee_presets, out.soil.fee.as_mut()) {
        let name = names[((u_fee * names.len() as f64) as usize).min(names.len() - 1)].clone();
        if !FEE_SOIL_NAMES.contains(&name.as_str()) {
            return Err(SimError::config(
                "uncertainty.soil.fee_presets",
                format!("unknown soil `{name}`"),
            ));
        }
        // The named soil replaces the nominal one entirely (explicit values would otherwise override it).
        fee.preset = Some(name.clone());
        (
            fee.gamma,
            fee.phi_deg,
            fee.cohesion,
            fee.delta_deg,
            fee.adhesion,
        ) = (None, None, None, None, None);
        fee_preset = Some(name);
    }
    if let Some(scale) = m.link_mass {
        let links = [
            &mut out.links.boom,
            &mut out.links.stick,
            &mut out.links.bucket,
        ];
        for (i, link) in links.into_iter().enumerate() {
            let f = 1.0 + scale * (2.0 * u_links[i] - 1.0);
            link.mass *= f;
            link.inertia_com *= f;
            put(format!("links.{}.mass", JOINTS[i]), link.mass);
        }
    }
    if let Some(range) = m.payload {
        let payload = within(range, u_payload);
        out.links.bucket.mass += payload;
        put("payload".into(), payload);
    }
    if let Some(range) = m.bulk_modulus {
        out.hydraulics.bulk_modulus = within(range, u_bulk);
        put(
            "hydraulics.bulk_modulus".into(),
            out.hydraulics.bulk_modulus,
        );
    }
    if let Some(valve) = out.hydraulics.valve.as_mut() {
        if let Some(scale) = m.cylinder_friction {
            for i in 0..3 {
                let f = 1.0 + scale * (2.0 * u_friction[i] - 1.0);
                valve.viscous_friction[i] *= f;
                valve.coulomb_friction[i] *= f;
                put(
                    format!("hydraulics.valve.viscous_friction[{i}]"),
                    valve.viscous_friction[i],
                );
                put(
                    format!("hydraulics.valve.coulomb_friction[{i}]"),
                    valve.coulomb_friction[i],
                );
            }
        }
        if let Some(scale) = m.flow_gain {
            for i in 0..3 {
                valve.valve_flow_nominal[i] *= 1.0 + scale * (2.0 * u_flow[i] - 1.0);
                put(
                    format!("hydraulics.valve.valve_flow_nominal[{i}]"),
                    valve.valve_flow_nominal[i],
                );
            }
        }
    }

    let tm = &spread.timing;
    let dt = out.simulation.dt;
    // A delay is a whole number of physics steps (`delay::LoopSteps`): the draw is rounded to the nearest.
    let whole = |d: f64| (d / dt).round() * dt;
    if let Some(range) = tm.sensor_delay {
        out.timing.sensor_delay = whole(within(range, u_sensor));
        put("timing.sensor_delay".into(), out.timing.sensor_delay);
    }
    if let Some(range) = tm.actuator_delay {
        out.timing.actuator_delay = whole(within(range, u_actuator));
        put("timing.actuator_delay".into(), out.timing.actuator_delay);
    }
    let late = tm
        .sensor_late_probability
        .filter(|p| *p > 0.0)
        .map(|probability| LateMeasurements {
            probability,
            seed: late_seed,
        });

    let strength = along_path(cfg, field_seed, &mut values)?;
    if let Some(name) = fee_preset {
        values.push(("soil.fee.preset".into(), Value::Text(name)));
    }
    out.uncertainty = None;
    out.validate()?;
    Ok(Draw {
        config: out,
        noise_seed,
        strength,
        late,
        values,
    })
}

/// The factor on the soil force at each terrain node (field times stones), or `None` if neither is given; its
/// summary over the levelling path goes to `values`.
fn along_path(
    cfg: &Config,
    field_seed: u64,
    values: &mut Vec<(String, Value)>,
) -> Result<Option<Vec<f64>>> {
    let Some(s) = cfg.uncertainty.as_ref().map(|u| &u.soil) else {
        return Ok(None);
    };
    let field = s.field_cov.filter(|c| *c > 0.0);
    let stones = s.stones_per_metre.filter(|r| *r > 0.0);
    if field.is_none() && stones.is_none() {
        return Ok(None);
    }
    let t = &cfg.soil.terrain;
    let grid = Terrain::flat(t.x_min, t.x_max, t.resolution, t.ground_z);
    let n = grid.len();
    let mut rng = ChaCha8Rng::seed_from_u64(field_seed);
    let mut factor = vec![1.0; n];
    if let Some(cov) = field {
        let length = s.correlation_length.ok_or_else(|| {
            SimError::config(
                "uncertainty.soil.correlation_length",
                "required when uncertainty.soil.field_cov is given",
            )
        })?;
        // A stationary Gauss-Markov field sampled exactly on the grid: corr(g(x), g(x + d)) = exp(-d / length).
        let a = (-t.resolution / length).exp();
        let b = (1.0 - a * a).sqrt();
        let mut g: f64 = StandardNormal.sample(&mut rng);
        for f in factor.iter_mut() {
            *f = lognormal_factor(cov, g);
            let z: f64 = StandardNormal.sample(&mut rng);
            g = a * g + b * z;
        }
    }
    let lv = &cfg.levelling;
    let (p0, p1) = (lv.x_start.min(lv.x_end), lv.x_start.max(lv.x_end));
    let mut on_path = 0usize;
    if let (Some(rate), Some(lengths), Some(factors)) = (stones, s.stone_length, s.stone_factor) {
        // A Poisson process along the terrain: exponential gaps of mean 1 / rate.
        let mut x = t.x_min;
        loop {
            let gap: f64 = Exp1.sample(&mut rng);
            x += gap / rate;
            if x > t.x_max {
                break;
            }
            let (u_len, u_fac) = (uniform(&mut rng), uniform(&mut rng));
            let (half, k) = (0.5 * within(lengths, u_len), within(factors, u_fac));
            if x + half >= p0 && x - half <= p1 {
                on_path += 1;
            }
            let lo = (((x - half - t.x_min) / t.resolution).ceil().max(0.0)) as usize;
            let hi = ((((x + half - t.x_min) / t.resolution).floor()) as usize).min(n - 1);
            for f in factor.iter_mut().take(hi + 1).skip(lo) {
                *f *= k;
            }
        }
    }
    let path: Vec<f64> = (0..n)
        .filter(|&i| (p0..=p1).contains(&grid.x(i)))
        .map(|i| factor[i])
        .collect();
    if !path.is_empty() {
        let mean = path.iter().sum::<f64>() / path.len() as f64;
        let max = path.iter().cloned().fold(f64::MIN, f64::max);
        values.push(("soil.strength_mean".into(), Value::Number(mean)));
        values.push(("soil.strength_max".into(), Value::Number(max)));
    }
    if stones.is_some() {
        values.push(("soil.stones".into(), Value::Number(on_path as f64)));
    }
    Ok(Some(factor))
}

/// One run of a study: its draw (if the draw succeeded), its result and, if it finished, whether it stalled.
#[derive(Debug)]
pub struct StudyRun {
    pub index: u64,
    pub noise_seed: Option<u64>,
    pub values: Vec<(String, Value)>,
    pub result: Result<RunResult>,
    /// The drawn machine could not follow the reference (`crate::stall`).
    pub stall: Option<Stall>,
    /// Wall-clock time of the draw and the run, s (the one thing of a run that is not reproducible).
    pub wall_time_s: f64,
}

/// Run `index` of the study: draw, then the closed loop on the drawn machine and soil under `spec`.
pub fn run_one(
    cfg: &Config,
    reference: &Reference,
    spec: &ControllerSpec,
    seed: u64,
    index: u64,
) -> StudyRun {
    let started = std::time::Instant::now();
    let d = match draw(cfg, seed, index) {
        Ok(d) => d,
        Err(e) => {
            return StudyRun {
                index,
                noise_seed: None,
                values: Vec::new(),
                result: Err(e),
                stall: None,
                wall_time_s: started.elapsed().as_secs_f64(),
            }
        }
    };
    let result = spec.build(&d.config).and_then(|mut ctl| {
        let opts = RunOptions {
            seed: d.noise_seed,
            soil_strength: d.strength.map(Arc::new),
            late_measurements: d.late,
            ..Default::default()
        };
        run(&d.config, reference, ctl.as_mut(), &opts)
    });
    let stall = result
        .as_ref()
        .ok()
        .and_then(|r| stall::detect(&d.config, r));
    StudyRun {
        index,
        noise_seed: Some(d.noise_seed),
        values: d.values,
        result,
        stall,
        wall_time_s: started.elapsed().as_secs_f64(),
    }
}

/// The runs `indices` of the study in parallel on a pool of `threads` threads (0: rayon's default), in order.
pub fn run_study(
    cfg: &Config,
    reference: &Reference,
    spec: &ControllerSpec,
    seed: u64,
    indices: &[u64],
    threads: usize,
) -> Result<Vec<StudyRun>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::ThreadPool(e.to_string()))?;
    Ok(pool.install(|| {
        indices
            .par_iter()
            .map(|&i| run_one(cfg, reference, spec, seed, i))
            .collect()
    }))
}
