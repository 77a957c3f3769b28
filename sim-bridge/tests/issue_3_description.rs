//! Scene-file loading, validation errors that name the key, and the pinned robot hash.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use sim_bridge::hash::{robot_hash, robot_hash_hex};
use sim_bridge::scene::ScenarioGoal;
use sim_bridge::{ArmId, BaseRotation, DEFAULT_SCENE_TOML, Error, SceneFile};

fn err_of(src: &str) -> Error {
    SceneFile::from_toml_str(src).unwrap_err()
}

fn assert_path(e: &Error, want: &str) {
    let path = match e {
        Error::Parse { path, .. } | Error::Invalid { path, .. } => path.clone(),
        other => panic!("unexpected error kind {other:?}"),
    };
    assert_eq!(path, want, "error was: {e}");
    assert!(
        e.to_string().contains(want),
        "message must name the key: {e}"
    );
}

#[test]
fn default_scene_has_the_names_and_numbers() {
    let f = SceneFile::default_scene().unwrap();
    assert_eq!(f.default_scenario, "free_handoff");
    assert_eq!(f.default_setup().unwrap().name, "canonical");
    let names: Vec<_> = f.setups.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["canonical", "paper_gazebo"]);
    let sc: Vec<_> = f.scenarios.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        sc,
        [
            "free_handoff",
            "sphere_block",
            "narrow_gap",
            "negative_joint_goal",
            "paper_literal"
        ]
    );
    let pg = f.setup("paper_gazebo").unwrap();
    let g = pg.arm(ArmId::Gripper);
    assert_eq!(g.lengths.l1, 0.12945);
    assert_eq!(g.lengths.l4, 0.42281);
    assert_eq!(g.joint_offsets, [-1.3976, 0.2083, 1.6735, 0.0]);
    assert_eq!(g.tool_tip, [0.0, 0.0, -0.347]);
    assert!(matches!(g.base_rotation, BaseRotation::Quat(_)));
    let c = f.setup("canonical").unwrap();
    assert_eq!(
        c.arm(ArmId::Gripper).base_rotation,
        BaseRotation::Yaw("1.0471976".parse::<f64>().unwrap())
    );
    assert_eq!(c.needle.held_by, ArmId::Needle);
    assert_eq!(c.handoff.pos_tol, 0.002);
    assert_eq!(c.corridor.delta, 0.002);
    match f.scenario("free_handoff").unwrap().goal {
        ScenarioGoal::Handoff { jaw, expected } => {
            assert_eq!(jaw, 0.30);
            assert_eq!(expected, Some([0.1068, 0.1870, 1.7578, 0.0370, 0.30]));
        }
        g => panic!("{g:?}"),
    }
    assert_eq!(
        f.scenario("paper_literal").unwrap().obstacles.spheres[0].radius,
        0.15
    );
}

#[test]
fn missing_key_is_named() {
    let src = DEFAULT_SCENE_TOML.replacen("jaw_length = 0.034\n", "", 1);
    assert_path(&err_of(&src), "setup[1].arm[1].jaw_length");
    let src = DEFAULT_SCENE_TOML.replacen("pregrasp_offset = 0.010", "", 1);
    assert_path(&err_of(&src), "setup[0].handoff.pregrasp_offset");
    let src = DEFAULT_SCENE_TOML.replacen("default_scenario = \"free_handoff\"", "", 1);
    assert_path(&err_of(&src), "default_scenario");
}

#[test]
fn unknown_key_is_named() {
    let src = DEFAULT_SCENE_TOML.replacen(
        "base_yaw = 1.0471976",
        "base_yaw = 1.0471976\nbase_pitch = 0.0",
        1,
    );
    assert_path(&err_of(&src), "setup[0].arm[1].base_pitch");
    let src = DEFAULT_SCENE_TOML.replacen("l3 = 0.2185,", "l3 = 0.2185, l6 = 1.0,", 1);
    assert_path(&err_of(&src), "setup[0].arm[0].lengths.l6");
    let src = DEFAULT_SCENE_TOML.replacen("radius = 0.030 }", "radius = 0.030, colour = 1 }", 1);
    assert_path(&err_of(&src), "scenario[1].scene.spheres[0].colour");
}

#[test]
fn negative_radius_is_named() {
    let src = DEFAULT_SCENE_TOML.replacen("radius = 0.030 }", "radius = -0.030 }", 1);
    assert_path(&err_of(&src), "scenario[1].scene.spheres[0].radius");
    let src = DEFAULT_SCENE_TOML.replacen("0.006, 0.004, 0.0025]", "0.006, -0.004, 0.0025]", 1);
    assert_path(&err_of(&src), "setup[0].arm[0].capsule_radii[6]");
    let src = DEFAULT_SCENE_TOML.replacen("radius = 0.0127 ", "radius = -0.0127 ", 1);
    assert_path(&err_of(&src), "setup[0].needle.radius");
}

#[test]
fn min_above_max_is_named() {
    let src = DEFAULT_SCENE_TOML.replacen(
        "joint_min = [-2.9671, -1.30, -2.80, -0.20, 0.0]",
        "joint_min = [-2.9671, -1.30, 2.90, -0.20, 0.0]",
        1,
    );
    assert_path(&err_of(&src), "setup[0].arm[0].joint_min[2]");
}

#[test]
fn nan_is_named() {
    let src = DEFAULT_SCENE_TOML.replacen("wire_diameter = 0.001", "wire_diameter = nan", 1);
    assert_path(&err_of(&src), "setup[0].needle.wire_diameter");
    let src = DEFAULT_SCENE_TOML.replacen(
        "base_xyz = [-0.25, 0.0, 1.15]",
        "base_xyz = [-0.25, nan, 1.15]",
        1,
    );
    assert_path(&err_of(&src), "setup[0].arm[0].base_xyz[1]");
    let src = DEFAULT_SCENE_TOML.replacen("floor_z = 0.0", "floor_z = inf", 1);
    assert_path(&err_of(&src), "scenario[0].scene.floor_z");
}

#[test]
fn other_bad_values_are_named() {
    // Wrong type.
    let src = DEFAULT_SCENE_TOML.replacen("jaw_length = 0.034", "jaw_length = \"long\"", 1);
    assert_path(&err_of(&src), "setup[1].arm[1].jaw_length");
    // Wrong array length.
    let src = DEFAULT_SCENE_TOML.replacen(
        "tool_tip = [0.0, 0.0, -0.347]",
        "tool_tip = [0.0, -0.347]",
        1,
    );
    assert_path(&err_of(&src), "setup[1].arm[1].tool_tip");
    // Scenario joints outside the limits.
    let src = DEFAULT_SCENE_TOML.replacen(
        "goal = [-0.90, -0.35, -0.40, -0.10, 0.0]",
        "goal = [-0.90, -0.35, -0.40, -0.30, 0.0]",
        1,
    );
    assert_path(&err_of(&src), "scenario[3].goal[3]");
    // Unknown link in the skip list.
    let src = DEFAULT_SCENE_TOML.replacen("[\"wrist\", \"shaft\"]", "[\"wrist\", \"sheft\"]", 1);
    assert_path(&err_of(&src), "setup[0].collision.self_skip[1][1]");
    // A quaternion that is not unit.
    let src = DEFAULT_SCENE_TOML.replacen(
        "[-0.0333, 0.1525, 0.5186, 0.8407]",
        "[-0.0333, 0.1525, 0.5186, 0.5]",
        1,
    );
    assert_path(&err_of(&src), "setup[1].arm[0].base_quat_xyzw");
    // Syntax error.
    assert!(matches!(err_of("[[setup]\nname = 1"), Error::Parse { .. }));
}

/// The pinned hashes. If the encoding or the shipped setups change, these change: update
/// them deliberately (every process of a stack must agree on them).
#[test]
fn hash_is_pinned() {
    let f = SceneFile::default_scene().unwrap();
    assert_eq!(
        robot_hash_hex(f.setup("canonical").unwrap()),
        "0bfb7af4eae1c4f5"
    );
    assert_eq!(
        robot_hash_hex(f.setup("paper_gazebo").unwrap()),
        "050af761b412011b"
    );
}

#[test]
fn hash_covers_the_setup_only() {
    let f = SceneFile::default_scene().unwrap();
    let base = robot_hash(f.setup("canonical").unwrap());
    // Scenarios and obstacles do not change it.
    let src = DEFAULT_SCENE_TOML
        .replacen("radius = 0.030 }", "radius = 0.031 }", 1)
        .replacen("expect_blocked = false", "expect_blocked = true", 1);
    let g = SceneFile::from_toml_str(&src).unwrap();
    assert_eq!(robot_hash(g.setup("canonical").unwrap()), base);
    // Any setup value does, down to the last bit.
    for (from, to) in [
        ("0.006, 0.004, 0.0025]", "0.006, 0.004, 0.0026]"),
        ("delta = 0.002\n", "delta = 0.0020000000000000009\n"),
        ("hold = 0.30 ", "hold = 0.31 "),
        ("check_orientation = true", "check_orientation = false"),
        (", [\"wrist\", \"shaft\"]", ""),
        ("jaw_opening = true", "jaw_opening = false"),
    ] {
        let src = DEFAULT_SCENE_TOML.replacen(from, to, 1);
        assert_ne!(src, DEFAULT_SCENE_TOML, "{from}");
        let g = SceneFile::from_toml_str(&src).unwrap();
        assert_ne!(
            robot_hash(g.setup("canonical").unwrap()),
            base,
            "{from} -> {to}"
        );
    }
    // Stable across repeated loads.
    let again = SceneFile::default_scene().unwrap();
    assert_eq!(robot_hash(again.setup("canonical").unwrap()), base);
}
