use super::*;

fn parse(text: &str) -> Result<RunConfig, ScanError> {
    RunConfig::from_toml_str(Path::new("run.toml"), text)
}

fn error_of(text: &str) -> String {
    parse(text).expect_err(text).to_string()
}

#[test]
fn defaults_round_trip_through_toml() {
    let text = RunConfig::default().to_toml_string();
    let back = parse(&text).expect("the default configuration parses");
    assert_eq!(back, RunConfig::default());
    assert_eq!(back.to_toml_string(), text);
    assert_eq!(back.hash(), RunConfig::default().hash());
    // The defaults are the library's own.
    assert_eq!(back.localize, LocalizeParams::default());
    assert_eq!(back.perception.segment, SegmentParams::default());
    assert_eq!(back.perception.analytic, AnalyticParams::default());
    assert_eq!(back.policy.settings(), PolicySettings::default());
}

#[test]
fn an_empty_file_is_the_default_configuration() {
    assert_eq!(parse("").unwrap(), RunConfig::default());
    assert_eq!(
        parse("[policy]\n[localize.range]\n").unwrap(),
        RunConfig::default()
    );
}

#[test]
fn values_are_read() {
    let c = parse(
        "[perception]\ngrasp_model = \"analytic\"\ngrasp_scoring = \"raw\"\n\
         [policy]\ntau = 0.5\nrf_kernel = \"paper\"\n\
         [localize.range]\nloss = { kind = \"huber\", scale = 0.02 }\n\
         [episode]\nmax_actions = 9\navoid_repeated_grasps = true\n\
         replan_unheld_repeats = true\n",
    )
    .unwrap();
    assert_eq!(c.perception.grasp_model, GraspModel::Analytic);
    assert_eq!(c.perception.grasp_scoring, GraspScoringKind::Raw);
    assert_eq!(c.policy.tau, 0.5);
    assert_eq!(c.policy.rf_kernel, RfKernelModel::Paper);
    assert_eq!(
        c.localize.range.loss,
        crate::rf::localize::RobustLoss::Huber { scale: 0.02 }
    );
    assert_eq!(c.episode.max_actions, 9);
    assert!(c.episode.avoid_repeated_grasps);
    assert!(!RunConfig::default().episode.avoid_repeated_grasps);
    assert!(c.episode.replan_unheld_repeats);
    assert!(!RunConfig::default().episode.replan_unheld_repeats);
    assert_ne!(c.hash(), RunConfig::default().hash());
}

#[test]
fn unknown_fields_are_refused_by_name() {
    let err = error_of("[policy]\ntau = 0.8\ntua = 0.7\n");
    assert!(err.contains("run.toml") && err.contains("tua"), "{err}");
    let err = error_of("[perception.segment]\nmin_height = 0.01\n");
    assert!(err.contains("min_height"), "{err}");
    let err = error_of("[robot]\nmax_opening_m = 0.1\n");
    assert!(err.contains("robot"), "{err}");
    let err = error_of("[localize.range]\nloss = { kind = \"cauchy\", scale = 0.1, extra = 1 }\n");
    assert!(err.contains("extra"), "{err}");
}

#[test]
fn wrong_types_name_the_field_and_the_value() {
    let err = error_of("[policy]\ntau = \"high\"\n");
    assert!(
        err.contains("policy.tau") && err.contains("\"high\""),
        "{err}"
    );
    let err = error_of("[episode]\nmax_actions = -3\n");
    assert!(
        err.contains("episode.max_actions") && err.contains("-3"),
        "{err}"
    );
    let err = error_of("[policy]\nrf_kernel = \"gaussian\"\n");
    assert!(
        err.contains("policy.rf_kernel") && err.contains("gaussian"),
        "{err}"
    );
}

#[test]
fn out_of_range_values_name_the_field_and_the_value() {
    for (text, field, value) in [
        ("[policy]\ntau = 1.5\n", "policy.tau", "1.5"),
        ("[policy]\ntau = -0.1\n", "policy.tau", "-0.1"),
        ("[policy]\ngamma = 0\n", "policy.gamma", "0"),
        (
            "[policy]\nlookahead_min_success = 0\n",
            "policy.lookahead_min_success",
            "0",
        ),
        ("[policy]\ntau = nan\n", "policy.tau", "NaN"),
        (
            "[map]\nresolution_m = -0.025\n",
            "map.resolution_m",
            "-0.025",
        ),
        (
            "[perception.segment]\nmin_height_m = -1\n",
            "perception.segment.min_height_m",
            "-1",
        ),
        (
            "[perception.analytic]\nmax_opening_m = 0\n",
            "perception.analytic.max_opening_m",
            "0",
        ),
        (
            "[perception.target_color]\nhue_ranges = [[10, 5]]\n",
            "perception.target_color.hue_ranges[0]",
            "[10, 5]",
        ),
        (
            "[localize.phase]\nloss = { kind = \"huber\", scale = -1 }\n",
            "localize.phase.loss.scale",
            "-1",
        ),
        (
            "[episode]\nmax_empty_grasps = 0\n",
            "episode.max_empty_grasps",
            "0",
        ),
    ] {
        let err = error_of(text);
        assert!(
            err.contains("run.toml") && err.contains(field) && err.contains(value),
            "{text}: {err}"
        );
    }
}

#[test]
fn the_hash_ignores_file_paths_only() {
    let mut c = RunConfig::default();
    c.perception.weights = Some("/somewhere/models".into());
    c.perception.grasp_success_model = Some("/somewhere/model.json".into());
    assert_eq!(c.hash(), RunConfig::default().hash());
    c.perception.segment.min_area_m2 *= 2.0;
    assert_ne!(c.hash(), RunConfig::default().hash());
    assert_eq!(RunConfig::default().hash().len(), 16);
}

#[test]
fn the_gripper_is_one_table_read_checked_and_hashed() {
    assert_eq!(RunConfig::default().gripper, GripperSpec::default());
    assert!(
        RunConfig::default()
            .to_toml_string()
            .contains("[gripper.slip]")
    );
    let c = parse("[gripper]\nmax_opening_m = 0.11\n[gripper.slip]\nbase = 0.1\n").unwrap();
    assert_eq!(c.gripper.max_opening_m, 0.11);
    assert_eq!(c.gripper.slip.base, 0.1);
    assert_eq!(c.gripper.pad_width_m, GripperSpec::default().pad_width_m);
    assert_ne!(c.hash(), RunConfig::default().hash());
    let err = error_of("[gripper]\njaw_tolerance_m = 0.05\n");
    assert!(
        err.contains("gripper.jaw_tolerance_m") && err.contains("0.05"),
        "{err}"
    );
    let err = error_of("[gripper.slip]\nmax = 2.0\n");
    assert!(err.contains("gripper.slip.max"), "{err}");
    let err = error_of("[gripper]\nopening_m = 0.1\n");
    assert!(err.contains("opening_m"), "{err}");
}

#[test]
fn the_analytic_models_old_jaw_keys_say_where_they_went() {
    let err = error_of("[perception.analytic]\ngrasp_depth_m = 0.02\n");
    assert!(
        err.contains("perception.analytic.grasp_depth_m") && err.contains("gripper.grasp_depth_m"),
        "{err}"
    );
    let err = error_of("[perception.analytic]\nmargin_m = 0.004\npad_width_m = 0.02\n");
    assert!(err.contains("gripper.pad_width_m"), "{err}");
}
