use super::*;
use cell_client::records::read_summary;
use cell_models::cycle_time::lower_bound;
use cell_shared::config::PlannerMode;

fn summary(config: &CellConfig) -> CycleSummary {
    let phase_times = CyclePhaseTimes {
        measuring_s: 1.1,
        settling_s: 0.8,
        awaiting_angle_s: 2.4,
        approach_s: 0.6,
        striking_s: 1.22,
    };
    CycleSummary {
        cycle_id: 7,
        converged: true,
        strikes: 4,
        final_offset_m: 1e-6,
        true_offset_m: None,
        strategy: Strategy::Adaptive,
        end: CycleEnd::Converged,
        motion_reason: None,
        tolerance_m: 2.5e-6,
        end_detail: None,
        plant_time_s: 6.2,
        wall_time_s: 0.1,
        planner_mode: Some(PlannerMode::OnTheFly),
        cycle_time_s: 6.12,
        phase_times,
        lower_bound: lower_bound(config, 20e-3),
        lower_bound_start_offset_m: 20e-3,
        form: MeasuredForm::default(),
        true_roundness_m: None,
    }
}

fn recorder(measurements: Vec<(f64, f64)>, strikes: Vec<CycleEvent>) -> CycleRecorder {
    CycleRecorder {
        cycle_id: 7,
        partial: PathBuf::new(),
        origin: Origin::NewCell,
        traffic_error: None,
        config_sources: Value::Null,
        measurements,
        strikes,
        end: None,
        axes_at_rest_at_end: Some(true),
    }
}

#[test]
fn summary_json_has_the_cycle_time_its_phases_and_the_lower_bound() {
    let config = CellConfig::default();
    let summary = summary(&config);
    let strike = CycleEvent {
        kind: CycleEventKind::Strike.code(),
        strike_number: 1,
        planner_mode: PlannerMode::OnTheFly.code(),
        table_velocity_rad_per_s: 6.0,
        cycle_time_s: 0.7,
        ..Default::default()
    };
    let recorder = recorder(vec![(20e-3, 1.0)], vec![strike]);
    let v = recorder.summary_json(&config, Ok(&summary));
    let result = &v["result"];
    assert_eq!(result["planner_mode"], "on-the-fly");
    assert_eq!(result["cycle_time_s"], 6.12);
    assert!((result["cycle_time_lower_bound_s"].as_f64().unwrap() - 4.600_208).abs() < 1e-6, "{result}");
    assert_eq!(
        result["phase_times_s"],
        json!({"measuring": 1.1, "settling": 0.8, "awaiting_angle": 2.4, "approach": 0.6, "striking": 1.22})
    );
    let bound = &v["cycle_time_lower_bound"];
    assert_eq!(bound["total_s"], result["cycle_time_lower_bound_s"]);
    assert_eq!((bound["strikes"].as_u64(), bound["start_offset_um"].as_f64()), (Some(4), Some(20000.0)));
    assert!((bound["first_strike_s"].as_f64().unwrap() - 0.600_208).abs() < 1e-6, "{bound}");
    assert_eq!(
        (bound["between_strikes_s"].as_f64(), bound["final_measurement_s"].as_f64()),
        (Some(3.0), Some(1.0))
    );
    let strike = &v["strikes"][0];
    assert_eq!(
        (strike["planner_mode"].as_str(), strike["table_velocity_rad_per_s"].as_f64()),
        (Some("on-the-fly"), Some(6.0))
    );
    assert_eq!(strike["cycle_time_s"], 0.7);
}

/// The form as the record gives it: in `summary.json`'s result, in `strikes.csv`'s rows
/// whose measurement was a whole turn (the final row's is the cycle's), and as `form.svg`.
#[test]
fn the_record_states_the_measured_form() {
    let config = CellConfig::default();
    let mut form = MeasuredForm { peak_to_valley_m: 1.2e-6, ..Default::default() };
    form.cos_m[2] = 0.6e-6;
    let summary = CycleSummary { form, true_roundness_m: Some(1.25e-6), ..summary(&config) };
    let strike = |n: u32, form: MeasuredForm| CycleEvent {
        kind: CycleEventKind::Strike.code(),
        strike_number: n,
        form,
        ..Default::default()
    };
    let recorder = recorder(
        vec![(20e-3, 1.0), (0.3e-3, 1.0), (1e-6, 1.0)],
        vec![strike(1, MeasuredForm::default()), strike(2, form)],
    );
    let result = &recorder.summary_json(&config, Ok(&summary))["result"];
    assert_eq!(
        (result["roundness_um"].as_f64(), result["true_roundness_um"].as_f64()),
        (Some(1.2), Some(1.25))
    );
    assert_eq!(result["form_lobes"][0]["lobes"], 2);
    let csv = recorder.strikes_csv();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let column = rows[0].iter().position(|h| *h == "roundness_um").expect("a roundness column");
    assert_eq!((rows[1][column], rows[2][column]), ("", "1.2000"), "{csv}");
    let svg = recorder.form_svg(&config, Ok(&summary));
    svg::check::check_readable(&svg, "run-form");
    assert!(svg.contains("class=\"profile\"") && svg.contains("peak-to-valley"), "{svg}");
}

/// A real cycle id is 16 to 19 digits: in the title it would drown what the chart shows.
#[test]
fn the_plots_keep_the_cycle_id_in_the_subtitle_and_draw_pushes_as_pushes() {
    let config = CellConfig::default();
    let summary = CycleSummary { cycle_id: 1_797_712_478_279_446_123, ..summary(&config) };
    let impulse = |n: u32, mode: ImpulseMode, after_m: f64| CycleEvent {
        kind: CycleEventKind::Strike.code(),
        strike_number: n,
        mode: mode.code(),
        offset_after_m: after_m,
        ..Default::default()
    };
    let strikes = vec![impulse(1, ImpulseMode::Strike, 40e-6), impulse(2, ImpulseMode::Push, 1e-6)];
    let recorder = CycleRecorder {
        cycle_id: summary.cycle_id,
        ..recorder(vec![(2e-3, 1.0), (40e-6, 4.1), (1e-6, 4.0)], strikes)
    };
    for (name, svg) in [
        ("run-offset", recorder.offset_svg(Ok(&summary), summary.strategy, summary.tolerance_m)),
        ("run-polar", recorder.polar_svg(&config, Ok(&summary), summary.tolerance_m)),
    ] {
        svg::check::check_readable(&svg, name);
        let texts: Vec<String> = svg::check::labels(&svg).into_iter().map(|l| l.0).collect();
        assert!(!texts[0].contains("1797712478279446123"), "{name}: title {:?}", texts[0]);
        assert!(
            texts[1].contains("cycle 1797712478279446123") && texts[1].contains("centred"),
            "{name}: {:?}",
            texts[1]
        );
        let marks: Vec<String> = svg::check::markers(&svg, "mark").into_iter().map(|m| m.0).collect();
        assert_eq!(marks, ["start", "strike", "push"], "{name}");
    }
}

#[test]
fn the_plots_of_a_cycle_that_measured_nothing_say_it_is_not_centred() {
    let config = CellConfig::default();
    let summary = CycleSummary {
        converged: false,
        strikes: 0,
        final_offset_m: f64::NAN,
        end: CycleEnd::ProbeFrozen,
        ..summary(&config)
    };
    let recorder = recorder(Vec::new(), Vec::new());
    for (name, svg) in [
        ("frozen-offset", recorder.offset_svg(Ok(&summary), summary.strategy, summary.tolerance_m)),
        ("frozen-polar", recorder.polar_svg(&config, Ok(&summary), summary.tolerance_m)),
    ] {
        svg::check::check_readable(&svg, name);
        assert!(svg::check::markers(&svg, "mark").is_empty(), "{name}: a point drawn");
        let texts: Vec<String> = svg::check::labels(&svg).into_iter().map(|l| l.0).collect();
        assert!(texts.iter().any(|t| t == svg::NOT_MEASURED), "{name}: {texts:?}");
        assert!(texts[1].contains("NOT centred: the probe reading froze"), "{name}: {:?}", texts[1]);
    }
}

fn done(end: CycleEnd) -> CycleEvent {
    CycleEvent {
        cycle_id: 7,
        kind: CycleEventKind::Done.code(),
        end: end.code(),
        strike_number: 4,
        offset_after_m: 0.712e-6,
        ..Default::default()
    }
}

/// A record written as lost after the cycle's end (the cell brought down before the
/// slide was home) says how it ended; one lost before its end says that is unknown.
#[test]
fn a_lost_record_says_how_the_cycle_ended_or_that_it_is_unknown() {
    let config = CellConfig::default();
    let mut recorder = recorder(vec![(20e-3, 1.0)], Vec::new());
    let unknown = recorder.summary_json(&config, Err("the cell was brought down"));
    assert_eq!(
        unknown["result"],
        json!({"lost": "the cell was brought down", "converged": null, "converged_known": false, "strikes": 0})
    );
    assert!(recorder.subtitle(Err("down"), Strategy::Adaptive).contains("result unknown"));
    recorder.on_event(&done(CycleEnd::Converged));
    let known = recorder.summary_json(&config, Err("the cell was brought down"));
    assert_eq!(
        known["result"],
        json!({"lost": "the cell was brought down", "converged": true, "converged_known": true,
               "end": "offset inside tolerance", "strikes": 4, "final_offset_um": 0.712})
    );
    assert!(!recorder.subtitle(Err("down"), Strategy::Adaptive).contains("NOT centred"));
    recorder.on_event(&done(CycleEnd::StrikeLimit));
    assert_eq!(recorder.summary_json(&config, Err("x"))["result"]["converged"], false);
}

/// A torn recording as a killed recorder leaves it: the chunk written out at the
/// cycle's end (`Traffic::flush`), then no footer.
fn torn_recording(path: &Path, events: &[CycleEvent]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut writer =
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)).create(file).unwrap();
    let schema = writer.add_schema("cell.CycleEvent", "jsonschema", b"{}").unwrap();
    let channel = writer.add_channel(schema, "cell/cycle-events", "json", &Default::default()).unwrap();
    for (n, e) in events.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: n as u32,
            log_time: n as u64,
            publish_time: 0,
        };
        let json = serde_json::to_vec(&crate::recording::typed::to_json(e)).unwrap();
        writer.write_to_known_channel(&header, &json).unwrap();
    }
    writer.flush().unwrap();
    // Killed: no footer, no drop (which would finish the file).
    std::mem::forget(writer);
}

/// A killed recorder's `.incomplete` folder is finished as lost with the end its
/// recording holds (another cycle's end is not taken), or as unknown without one.
#[test]
fn a_stale_record_takes_its_end_from_its_torn_recording() {
    let runs = std::env::temp_dir().join(format!("stale-records-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&runs);
    let mut config = CellConfig::default();
    config.supervisor.runs_dir = runs.display().to_string();
    let other = CycleEvent { cycle_id: 8, ..done(CycleEnd::StrikeLimit) };
    let strike = CycleEvent { kind: CycleEventKind::Strike.code(), ..done(CycleEnd::None) };
    for (id, events) in [(7, vec![other, strike, done(CycleEnd::Converged)]), (9, vec![other])] {
        let folder = runs.join(format!("{id}{INCOMPLETE}"));
        std::fs::create_dir_all(&folder).unwrap();
        torn_recording(&folder.join("recording.mcap"), &events);
    }
    let mut done = finish_stale(&config);
    done.sort();
    assert_eq!(done.iter().map(|d| d.0).collect::<Vec<_>>(), [7, 9], "{done:?}");
    let result =
        |id: u64| read_summary(&runs.join(id.to_string()).join("summary.json")).unwrap()["result"].clone();
    let (seven, nine) = (result(7), result(9));
    assert_eq!((&seven["converged"], &seven["converged_known"]), (&json!(true), &json!(true)), "{seven}");
    assert_eq!((&seven["end"], &seven["strikes"]), (&json!("offset inside tolerance"), &json!(4)), "{seven}");
    assert_eq!((&nine["converged"], &nine["converged_known"]), (&Value::Null, &json!(false)), "{nine}");
    std::fs::remove_dir_all(&runs).unwrap();
}
