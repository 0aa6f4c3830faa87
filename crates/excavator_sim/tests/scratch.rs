use excavator_sim::config::{ArmBackend, Config, SoilModel};
use excavator_sim::Plant;
#[test]
fn scratch() {
    let mut cfg = Config::preset("realistic").unwrap();
    cfg.noise.enabled = false;
    cfg.soil.model = SoilModel::None;
    cfg.simulation.backend = ArmBackend::Analytic;
    if let Ok(s) = std::env::var("PF") { let v: f64 = s.parse().unwrap(); cfg.hydraulics.valve.as_mut().unwrap().pressure_feedback = [v;3]; }
    if let Ok(s) = std::env::var("KP") { let v: Vec<f64> = s.split(',').map(|x| x.parse().unwrap()).collect(); cfg.hydraulics.valve.as_mut().unwrap().kp = [v[0],v[1],v[2]]; }
    for j in 0..3 {
        let mut plant = Plant::new(&cfg, 0, false).unwrap();
        let q0 = [0.35, -1.3, -0.6];
        plant.reset(&q0, None).unwrap();
        plant.step(None, 5000).unwrap();
        let y0 = plant.cylinder_lengths().unwrap();
        let drift = plant.q()[0]-q0[0];
        let mut u = y0; u[j] += 0.005;
        plant.set_command(&u).unwrap();
        let t0 = plant.t();
        let mut peak: f64 = 0.0; let mut t63 = None;
        let mut last = 0.0;
        while plant.t() < t0 + 1.5 {
            plant.step(None, 10).unwrap();
            let x = (plant.cylinder_lengths().unwrap()[j] - y0[j]) / 0.005;
            peak = peak.max(x);
            if t63.is_none() && x > 0.632 { t63 = Some(plant.t() - t0); }
            last = x;
        }
        println!("cyl {j}: hold drift {drift:.2e}, t63 {:?} (1/t63 {:.1}), peak {peak:.3}, final {last:.3}, p {:?}", t63, 1.0/t63.unwrap_or(1e9), plant.pressures().map(|x| (x/1e5).round()/10.0));
    }
}
