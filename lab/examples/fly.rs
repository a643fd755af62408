use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = CellConfig::from_toml_with_overrides("", &args).unwrap();
    let mut lab = Lab::new(&config);
    let end = lab.run_cycle(&start_request(&config), 400_000, |e, plant| {
        let t = plant.ground_truth();
        println!(
            "{:>8.3}s {:?} #{} before {:.3e} after {:.3e} v {:.4} vb {:.4} va {:.4} w {:.2} true {:.3e} contacts {} end {} reason {} times {:?}",
            e.plant_time_ns as f64 * 1e-9,
            e.event_kind().unwrap(),
            e.strike_number,
            e.offset_before_m,
            e.offset_after_m,
            e.commanded_velocity_m_per_s,
            e.velocity_before_contact_m_per_s,
            e.velocity_after_contact_m_per_s,
            e.table_velocity_rad_per_s,
            t.offset_m(),
            t.contacts,
            e.end,
            e.motion_reason,
            e.phase_times
        );
    });
    println!("end {end:?}");
}
