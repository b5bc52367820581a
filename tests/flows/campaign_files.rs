//! Campaign parsing and validation: every bundled campaign is valid; bad input is rejected before
//! any simulation with the field path, the value, what is allowed, and the TOML location.

use quadmc::campaign::Campaign;
use quadmc::campaign::error::CampaignError;
use quadmc::campaign::paths::{locate, parse_override};

fn parse(text: &str) -> Result<Campaign, CampaignError> {
    Campaign::parse(text, "test.toml")
}

const MINIMAL: &str = r#"
[campaign]
name = "t"

[[controller]]
name = "lqr"
type = "lqr"
"#;

fn with(extra: &str) -> String {
    format!("{MINIMAL}\n{extra}")
}

fn invalid_message(text: &str) -> String {
    match parse(text) {
        Err(e @ CampaignError::Invalid { .. }) => e.to_string(),
        Err(e) => panic!("expected a validation error, got {e}"),
        Ok(_) => panic!("accepted invalid campaign:\n{text}"),
    }
}

#[test]
fn every_bundled_campaign_is_valid() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let c = Campaign::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                path.file_stem().unwrap().to_str().unwrap(),
                c.name(),
                "file name and campaign name agree"
            );
            n += 1;
        }
    }
    assert!(n >= 9, "found {n} bundled campaigns");
}

#[test]
fn defaults_are_the_paper_tables_and_the_default_profile() {
    let c = parse(MINIMAL).unwrap();
    assert_eq!(*c.design(), quadmc::model::vehicle::VehicleParams::paper_nominal());
    assert_eq!(*c.plant(), quadmc::model::vehicle::VehicleParams::paper_true());
    assert_eq!(
        c.scenario().commands,
        quadmc::model::scenario::default_command_profile()
    );
    assert_eq!(c.scenario().dt_s, 0.001);
    // The resolved campaign parses back to the same campaign.
    let again = parse(&c.resolved_toml()).unwrap();
    assert_eq!(again.resolved_toml(), c.resolved_toml());
}

#[test]
fn unknown_keys_are_rejected_with_their_location() {
    let e = parse(&with("[plant]\nmass = 1.9\nmas = 2.0\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field `mas`"), "{e}");
    assert!(e.contains(":11:7: plant.mas: unknown field `mas`"), "{e}");
    let e = parse(&MINIMAL.replace("type = \"lqr\"", "type = \"lqr\"\ngama = 1"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller[0].gama: unknown field `gama`"), "{e}");
    let e = parse(&MINIMAL.replace("type = \"lqr\"", "type = \"pid\""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller[0].type: unknown variant `pid`"), "{e}");
}

#[test]
fn a_missing_field_is_named() {
    let e = parse("[campaign]\nname = \"t\"\n").unwrap_err().to_string();
    assert!(e.contains("controller"), "{e}");
    let e = parse(&with("[scenario]\nfaults = [{ motor = 1, gamma = 0.5 }]\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("t_s"), "{e}");
}

#[test]
fn negative_mass_names_the_field_the_value_the_range_and_the_line() {
    let e = invalid_message(&with("[plant]\nmass = -1.95\n"));
    assert!(e.contains("plant.mass = -1.95"), "{e}");
    assert!(e.contains("> 0 (kg)"), "{e}");
    assert!(e.starts_with("test.toml:10:8"), "{e}");
}

#[test]
fn efficiency_outside_zero_one_is_rejected() {
    let e = invalid_message(&with("[plant]\ngamma = [1.0, 1.2, 1.0, 1.0]\n"));
    assert!(e.contains("plant.gamma[1] = 1.2") && e.contains("[0, 1]"), "{e}");
    let e = invalid_message(&with(
        "[scenario]\nfaults = [{ t_s = 10.0, motor = 1, gamma = -0.1 }]\n",
    ));
    assert!(e.contains("scenario.faults[0].gamma = -0.1"), "{e}");
    let e = invalid_message(&with("[scenario]\nfaults = [{ t_s = 10.0, motor = 5, gamma = 0.5 }]\n"));
    assert!(e.contains("scenario.faults[0].motor = 5") && e.contains("1-4"), "{e}");
}

#[test]
fn a_step_too_large_for_the_motor_time_constant_is_rejected() {
    let e = invalid_message(&with("[scenario]\ndt_s = 0.01\n"));
    assert!(e.contains("scenario.dt_s = 0.01") && e.contains("tau_motor"), "{e}");
}

#[test]
fn unphysical_inertia_and_cog_are_rejected() {
    let e = invalid_message(&with("[plant]\nixx = 0.001\nz_g = 0.2\ny_g = 0.2\n"));
    assert!(e.contains("positive definite"), "{e}");
    let e = invalid_message(&with("[plant]\nx_g = 0.3\n"));
    assert!(e.contains("plant.x_g = 0.3"), "{e}");
}

#[test]
fn command_profile_errors_name_the_entry() {
    let e = invalid_message(&with(
        "[scenario]\ncommands = [{ t_s = 0.0 }, { t_s = 5.0, phi_deg = 75.0 }]\n",
    ));
    assert!(e.contains("scenario.commands[1].phi_deg = 75"), "{e}");
    let e = invalid_message(&with(
        "[scenario]\ncommands = [{ t_s = 0.0 }, { t_s = 5.0 }, { t_s = 4.0 }]\n",
    ));
    assert!(
        e.contains("scenario.commands[2].t_s = 4") && e.contains("increase"),
        "{e}"
    );
    let e = invalid_message(&with("[scenario]\ncommands = [{ t_s = 1.0 }]\n"));
    assert!(e.contains("scenario.commands[0].t_s"), "{e}");
}

#[test]
fn controller_settings_are_validated() {
    let e = invalid_message(&format!(
        "{MINIMAL}\n[[controller]]\nname = \"m\"\ntype = \"mrac\"\ngamma = -5.0\n"
    ));
    assert!(e.contains("controller[1].gamma = -5"), "{e}");
    let e = invalid_message(&format!("{MINIMAL}\n[[controller]]\nname = \"lqr\"\ntype = \"mrac\"\n"));
    assert!(e.contains("unique"), "{e}");
    let e = invalid_message(&format!(
        "{MINIMAL}\n[[controller]]\nname = \"m\"\ntype = \"mrac\"\nprojection = {{ theta_max = 0.0 }}\n"
    ));
    assert!(e.contains("controller[1].projection.theta_max = 0"), "{e}");
}

#[test]
fn a_sweep_expands_into_named_controllers_in_file_order() {
    let c = parse(&format!(
        "{MINIMAL}\n[[controller]]\nname = \"mrac\"\ntype = \"mrac\"\nsweep.gamma = [0.1, 10.0]\nsweep.l_v = [\"computed\", \"zero\"]\n"
    ))
    .unwrap();
    let names: Vec<&str> = c.controllers().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "lqr",
            "mrac[gamma=0.1,l_v=computed]",
            "mrac[gamma=0.1,l_v=zero]",
            "mrac[gamma=10.0,l_v=computed]",
            "mrac[gamma=10.0,l_v=zero]"
        ]
    );
    let e = parse(&format!(
        "{MINIMAL}\n[[controller]]\nname = \"m\"\ntype = \"mrac\"\nsweep.gama = [1.0]\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("gama"), "{e}");
}

#[test]
fn overrides_apply_on_top_of_the_file() {
    let c = Campaign::parse_with_overrides(
        MINIMAL,
        "t",
        &[
            parse_override("scenario.dt_s=0.0005").unwrap(),
            parse_override("plant.mass=2.5").unwrap(),
        ],
    )
    .unwrap();
    assert_eq!(c.scenario().dt_s, 0.0005);
    assert_eq!(c.plant().mass, 2.5);
    assert!(Campaign::parse_with_overrides(MINIMAL, "t", &[parse_override("plant.mass=-1").unwrap()]).is_err());
}

#[test]
fn locate_finds_nested_and_indexed_paths() {
    let text = "[campaign]\nname = \"x\"\n\n[scenario]\nfaults = [\n  { t_s = 1.0, motor = 1, gamma = 0.5 },\n  { t_s = 2.0, motor = 7, gamma = 0.5 },\n]\n";
    assert_eq!(locate(text, "campaign.name"), Some((2, 8)));
    assert_eq!(locate(text, "scenario.faults[1].motor"), Some((7, 24)));
    assert_eq!(locate(text, "scenario.faults[1]"), Some((7, 3)));
}

#[test]
fn a_partial_plant_table_keeps_the_true_values_of_the_other_fields() {
    let true_plant = quadmc::model::vehicle::VehicleParams::paper_true();
    let c = parse(&with("[plant]\nmass = 1.5\n")).unwrap();
    assert_eq!(c.plant().mass, 1.5);
    assert_eq!(
        quadmc::model::vehicle::VehicleParams {
            mass: true_plant.mass,
            ..*c.plant()
        },
        true_plant,
        "only the listed field changes"
    );
    // An override of a field on a file without [plant] also keeps the rest.
    let c = Campaign::parse_with_overrides(MINIMAL, "test.toml", &[parse_override("plant.tau_motor=0.02").unwrap()])
        .unwrap();
    assert_eq!(c.plant().tau_motor, 0.02);
    assert_eq!(
        quadmc::model::vehicle::VehicleParams {
            tau_motor: true_plant.tau_motor,
            ..*c.plant()
        },
        true_plant
    );
}

#[test]
fn an_altitude_step_the_error_limit_would_end_is_rejected() {
    let e = invalid_message(&with(
        "[scenario]\ncommands = [{ t_s = 0.0 }, { t_s = 5.0, z_m = 12.0 }]\n",
    ));
    assert!(
        e.contains("scenario.commands[1].z_m = 12") && e.contains("max_altitude_error_m"),
        "{e}"
    );
    // The same step is fine once the limit allows it.
    parse(&with(
        "[scenario]\ncommands = [{ t_s = 0.0 }, { t_s = 5.0, z_m = 12.0 }]\nlimits.max_altitude_error_m = 20.0\n",
    ))
    .unwrap();
}

#[test]
fn yaw_outside_plus_minus_ninety_degrees_is_rejected() {
    let e = invalid_message(&with(
        "[scenario]\ncommands = [{ t_s = 0.0 }, { t_s = 5.0, psi_deg = 95.0 }]\n",
    ));
    assert!(
        e.contains("scenario.commands[1].psi_deg = 95") && e.contains("(-90, 90)"),
        "{e}"
    );
    let e = invalid_message(&with("[scenario.initial]\npsi_deg = -90.0\n"));
    assert!(e.contains("scenario.initial.psi_deg = -90"), "{e}");
    let e = invalid_message(&with(
        "[uncertainty]\npsi0 = { dist = \"uniform\", low = -100.0, high = 10.0 }\n",
    ));
    assert!(
        e.contains("uncertainty.psi0.low = -100") && e.contains("(-90, 90"),
        "{e}"
    );
    let e = invalid_message(&with(
        "[uncertainty]\npsi0 = { dist = \"uniform\", low = 0.0, high = 90.0 }\n",
    ));
    assert!(e.contains("uncertainty.psi0") && e.contains("(-90, 90)"), "{e}");
}

/// Each campaign here flew before (exit 0) with every sample, or some, an invalid vehicle or a
/// vehicle the design cannot describe; each is now refused with the field and the reason.
#[test]
fn vehicles_that_cannot_exist_or_hover_and_degenerate_choices_are_rejected() {
    let e = invalid_message(&with(
        "[uncertainty]\nx_g = { dist = \"uniform\", low = 0.3, high = 0.4 }\n",
    ));
    assert!(
        e.contains("uncertainty.x_g = [0.3, 0.4]") && e.contains("inside the rotor arms"),
        "{e}"
    );
    // Partly beyond the arm: some samples would be invalid vehicles.
    let e = invalid_message(&with(
        "[uncertainty]\ny_g = { dist = \"uniform\", low = 0.2, high = 0.3 }\n",
    ));
    assert!(e.contains("uncertainty.y_g = [0.2, 0.3]"), "{e}");
    // Unbounded: no arm holds every draw.
    let e = invalid_message(&with(
        "[uncertainty]\nz_g = { dist = \"normal\", mean = 0.0, sd = 0.01 }\n",
    ));
    assert!(
        e.contains("uncertainty.z_g = [-inf, inf]") && e.contains("bound the distribution"),
        "{e}"
    );
    // Inside the arm (the sampled arm's shortest length counts).
    parse(&with(
        "[uncertainty]\nx_g = { dist = \"uniform\", low = -0.2, high = 0.2 }\n",
    ))
    .unwrap();
    let e = invalid_message(&with(
        "[uncertainty]\nx_g = { dist = \"uniform\", low = -0.2, high = 0.2 }\narm_length = { dist = \"uniform\", low = 0.15, high = 0.3 }\n",
    ));
    assert!(e.contains("arm_length = 0.15 m"), "{e}");
    // A heavy payload far out moves the combined CoG (m r_G + m_p r_p) / (m + m_p) past the arm:
    // 1.5 kg at 0.5 m on the 1.95 kg plant (x_G = 0.025 m) puts it at 0.23 m (inside), 3 kg at 0.31 m.
    let payload = |mass_hi: f64| {
        with(&format!(
            "[uncertainty.payload]\nmass = {{ dist = \"uniform\", low = 0.1, high = {mass_hi} }}\nx = {{ dist = \"uniform\", low = 0.4, high = 0.5 }}\ny = {{ dist = \"fixed\", value = 0.0 }}\nz = {{ dist = \"fixed\", value = 0.0 }}\nsize = [0.1, 0.1, 0.1]\n"
        ))
    };
    let plant = quadmc::model::vehicle::VehicleParams::paper_true();
    assert!((plant.mass * plant.x_g + 1.5 * 0.5) / (plant.mass + 1.5) < plant.arm_length);
    parse(&payload(1.5)).unwrap();
    let e = invalid_message(&payload(3.0));
    assert!(
        e.contains("uncertainty.payload.x = [0.4, 0.5]") && e.contains("a payload of 3 kg at 0.5 m"),
        "{e}"
    );
    // A design that cannot hover has no trim for the LQR.
    let e = invalid_message(&with("[design]\nmax_rotor_speed = 100.0\n"));
    assert!(
        e.contains("design.max_rotor_speed = 100") && e.contains("cannot hover"),
        "{e}"
    );
    // A plant that cannot hover is a vehicle to test, with a warning.
    let c = parse(&with("[plant]\nmax_rotor_speed = 100.0\n")).unwrap();
    assert!(
        c.warnings().iter().any(|w| w.contains("plant's rotors cannot hover")),
        "{:?}",
        c.warnings()
    );
    assert!(parse(MINIMAL).unwrap().warnings().is_empty());
    // Weights that sum to infinity normalise to nothing.
    let e = invalid_message(&with(
        "[uncertainty]\nk_f_w = { dist = \"choice\", values = [0.0, 0.1], weights = [1e308, 1e308] }\n",
    ));
    assert!(e.contains("uncertainty.k_f_w.weights") && e.contains("finite"), "{e}");
    // Fault sets that are all empty never fail a motor.
    let faults = |sets: &str| {
        with(&format!(
            "[uncertainty]\ngamma_1 = {{ dist = \"uniform\", low = 0.5, high = 1.0 }}\nfault_time = {{ dist = \"uniform\", low = 5.0, high = 15.0 }}\n[uncertainty.fault_motors]\nsets = {sets}\n"
        ))
    };
    for sets in ["[[]]", "[[], []]"] {
        let e = invalid_message(&faults(sets));
        assert!(
            e.contains("uncertainty.fault_motors.sets") && e.contains("every set is empty"),
            "{e}"
        );
    }
    parse(&faults("[[], [1]]")).unwrap();
}
