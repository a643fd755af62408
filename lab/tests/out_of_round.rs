//! Parts out of round on the in-process cell, judged by the simulator's truth: within
//! `part.roundness_tolerance_m` a part is centred on its least-squares circle and its
//! roundness reported as the truth states it; beyond, the cycle ends with that verdict.

use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;
use cell_shared::messages::{CycleEnd, CycleEventKind, MeasuredForm};

/// One cycle: its end, the form its `Done` event reports, and the truth at its end.
fn cycle(set: &[&str]) -> (Option<CycleEnd>, MeasuredForm, f64, f64) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let config = CellConfig::from_toml_with_overrides("", &set).expect("a valid configuration");
    let mut lab = Lab::new(&config);
    let mut form = MeasuredForm::default();
    let end = lab.run_cycle(&start_request(&config), 400_000, |e, _| {
        if e.event_kind() == Some(CycleEventKind::Done) {
            form = e.form;
        }
    });
    let truth = lab.servo.plant.ground_truth();
    (end, form, truth.offset_m(), truth.part_roundness_m)
}

#[test]
fn a_part_within_its_roundness_tolerance_is_centred_and_its_form_reported() {
    for (pv, seed) in [("0.5e-6", "1"), ("2e-6", "2"), ("4e-6", "3")] {
        let case = format!("form {pv}, seed {seed}");
        let (end, form, true_offset_m, true_roundness_m) =
            cycle(&[&format!("plant.form_peak_to_valley_m={pv}"), &format!("plant.seed={seed}")]);
        assert_eq!(end, Some(CycleEnd::Converged), "{case}");
        assert!(true_offset_m < 2.5e-6, "{case}: truly {true_offset_m} m off");
        let error = (form.peak_to_valley_m - true_roundness_m).abs();
        assert!(
            error < 0.2e-6 + 0.1 * true_roundness_m,
            "{case}: reported {form:?}, truly {true_roundness_m}"
        );
    }
}

/// 8 µm out of round against the default 5 µm: struck toward the axis until a whole turn
/// there measures it (twice), then that verdict; the reported form is the truth's.
#[test]
fn a_part_out_of_round_beyond_its_tolerance_ends_with_that_verdict() {
    let (end, form, true_offset_m, true_roundness_m) = cycle(&["plant.form_peak_to_valley_m=8e-6"]);
    assert_eq!(end, Some(CycleEnd::FormOutOfTolerance));
    assert!((true_roundness_m - 8e-6).abs() < 0.01e-6, "{true_roundness_m}");
    assert!((form.peak_to_valley_m - true_roundness_m).abs() < 0.2e-6 + 0.8e-6, "{form:?}");
    // Judged near the axis, where the form is told from the offset.
    assert!(true_offset_m < 30e-6, "{true_offset_m}");
}
