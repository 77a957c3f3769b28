//! The robot description and scene file: TOML format, serde, validation.
//!
//! The file holds `[[setup]]` entries (the robot description: two arms, jaw settings, needle,
//! handoff tolerances, corridor tolerance, self-collision skip list) and `[[scenario]]`
//! entries (start/goal joints and obstacles, see [`crate::scene`]). Every table denies unknown
//! keys, and every error names its key path (`setup[0].arm[1].capsule_radii[3]`).

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::ids::{ArmId, Link};
use crate::keypath;
use crate::scene::{Obstacles, Scenario, ScenarioGoal, Sphere};

/// Number of capsule radii per arm in the file (both jaw halves share the last one).
pub const NUM_RADII: usize = 8;
/// Upper bound on the spheres that model the needle (fixed-capacity arrays in collision).
pub const MAX_NEEDLE_SPHERES: usize = 64;

// ------------------------------------------------------------------------------------------
// Raw file format (what serde sees). `deny_unknown_fields` everywhere.
// ------------------------------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    default_scenario: String,
    setup: Vec<RawSetup>,
    scenario: Vec<RawScenario>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSetup {
    name: String,
    arm: Vec<RawArm>,
    jaw: RawJaw,
    needle: RawNeedle,
    handoff: RawHandoff,
    corridor: RawCorridor,
    collision: RawCollision,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLengths {
    l1: f64,
    l2: f64,
    l3: f64,
    l4: f64,
    l5: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawArm {
    name: String,
    base_xyz: [f64; 3],
    base_yaw: Option<f64>,
    base_quat_xyzw: Option<[f64; 4]>,
    lengths: RawLengths,
    joint_offsets: [f64; 4],
    joint_min: [f64; 5],
    joint_max: [f64; 5],
    vmax: [f64; 5],
    amax: [f64; 5],
    jmax: [f64; 5],
    tool_tip: [f64; 3],
    jaw_length: f64,
    capsule_radii: [f64; NUM_RADII],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJaw {
    closed: f64,
    open: f64,
    hold: f64,
    open_before_final_approach: bool,
    dwell_after_close: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNeedle {
    held_by: String,
    radius: f64,
    arc: f64,
    wire_diameter: f64,
    hold_s: f64,
    curl: i64,
    spheres: i64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHandoff {
    grasp_s: f64,
    pos_tol: f64,
    axis_tol_deg: f64,
    tangent_tol_deg: f64,
    check_orientation: bool,
    pregrasp_offset: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCorridor {
    delta: f64,
    joint_weights: [f64; 5],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCollision {
    self_skip: Vec<[String; 2]>,
    jaw_opening: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSphere {
    name: String,
    center: [f64; 3],
    radius: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObstacles {
    floor_z: f64,
    needle_margin: f64,
    spheres: Vec<RawSphere>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    setup: String,
    moving_arm: String,
    static_joints: [f64; 5],
    start: [f64; 5],
    goal: Option<[f64; 5]>,
    goal_jaw: Option<f64>,
    expected_goal: Option<[f64; 5]>,
    expect_blocked: bool,
    scene: RawObstacles,
}

// ------------------------------------------------------------------------------------------
// Validated model.
// ------------------------------------------------------------------------------------------

/// DH lengths of one arm (m), named as in the paper's table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lengths {
    /// Column drop (d of joint 1, negated).
    pub l1: f64,
    /// Lateral offset (d of the fixed joint 2).
    pub l2: f64,
    /// Elbow link (d of the fixed joint 4).
    pub l3: f64,
    /// Long link (a of joint 3).
    pub l4: f64,
    /// Wrist offset (a of joint 5).
    pub l5: f64,
}

/// Rotation of an arm base in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaseRotation {
    /// Rotation about world z by this angle (rad).
    Yaw(f64),
    /// A unit quaternion `[x, y, z, w]` (normalized at load; the file may carry 4 decimals).
    Quat([f64; 4]),
}

/// Joint limits of one arm as plain arrays `[t1, t2, t3, d, jaw]` (rad, m, s).
///
/// Plain arrays so that the wire-contract validator and the trajectory generator can take
/// them without depending on this crate's types.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limits.
    pub min: [f64; 5],
    /// Upper position limits.
    pub max: [f64; 5],
    /// Velocity limits (> 0).
    pub vmax: [f64; 5],
    /// Acceleration limits (> 0).
    pub amax: [f64; 5],
    /// Jerk limits (> 0).
    pub jmax: [f64; 5],
}

impl JointLimits {
    /// Whether `q` lies within the position limits (inclusive).
    pub fn contains(&self, q: &[f64; 5]) -> bool {
        (0..5).all(|i| q[i] >= self.min[i] && q[i] <= self.max[i])
    }
}

/// One arm of a setup.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDescription {
    /// Which arm this is.
    pub id: ArmId,
    /// Base position in the world (m).
    pub base_xyz: [f64; 3],
    /// Base orientation in the world.
    pub base_rotation: BaseRotation,
    /// DH lengths.
    pub lengths: Lengths,
    /// `q_dh = q + joint_offsets` for the 4 kinematic joints.
    pub joint_offsets: [f64; 4],
    /// Position, velocity, acceleration and jerk limits, jaw included.
    pub limits: JointLimits,
    /// Jaw grasp centre in frame 6 (m).
    pub tool_tip: [f64; 3],
    /// Length of each jaw half, pivot to tip (m).
    pub jaw_length: f64,
    /// Capsule radii: column, offset, link_l4, link_l3, wrist, carriage, shaft, jaw (m).
    pub capsule_radii: [f64; NUM_RADII],
}

/// Jaw settings shared by both arms (rad, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawSettings {
    /// Closed angle.
    pub closed: f64,
    /// Open angle (for the approach).
    pub open: f64,
    /// Angle when closed on the needle wire.
    pub hold: f64,
    /// Open during the first approach segment, fully open before the pre-grasp.
    pub open_before_final_approach: bool,
    /// Time closed on the needle before the holder may open (s).
    pub dwell_after_close: f64,
}

/// The suture needle: a circular arc carried by the holder's jaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeedleDescription {
    /// The arm holding it at the start of every scenario.
    pub held_by: ArmId,
    /// Arc radius (m).
    pub radius: f64,
    /// Arc angle (rad), 0 < arc <= 2 pi.
    pub arc: f64,
    /// Wire diameter (m).
    pub wire_diameter: f64,
    /// Arc fraction at the holder's jaw (0 = swage, 1 = point).
    pub hold_s: f64,
    /// +1 or -1: which side of the holder's y6 the arc centre lies.
    pub curl: f64,
    /// Number of spheres modelling the arc in collision (2..=64).
    pub spheres: usize,
}

/// Handoff goal definition and success tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoffTolerances {
    /// Arc fraction that the receiver grasps.
    pub grasp_s: f64,
    /// Max jaw-centre to grasp-point distance (m).
    pub pos_tol: f64,
    /// Max tool-axis angle from straight down (deg).
    pub axis_tol_deg: f64,
    /// Max angle between needle tangent and receiver x6 (deg).
    pub tangent_tol_deg: f64,
    /// Whether the success check includes the two angles.
    pub check_orientation: bool,
    /// Pre-grasp height above the grasp point along the tool axis (m).
    pub pregrasp_offset: f64,
}

/// The execution corridor of DESIGN.md §4 and the weighted joint metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corridor {
    /// Max weighted joint-space distance of the executed trajectory from the planned polyline.
    pub delta: f64,
    /// Metric weights `[t1, t2, t3, d, jaw]`: rad per rad, rad per m, rad per rad of jaw.
    pub joint_weights: [f64; 5],
}

/// One robot description: what the robot-description hash covers.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Setup name (`canonical`, `paper_gazebo`, ...).
    pub name: String,
    /// Arms indexed by [`ArmId::index`].
    pub arms: [ArmDescription; 2],
    /// Jaw settings.
    pub jaw: JawSettings,
    /// The needle.
    pub needle: NeedleDescription,
    /// The handoff.
    pub handoff: HandoffTolerances,
    /// Corridor tolerance and metric.
    pub corridor: Corridor,
    /// Extra self-collision pairs to skip (besides adjacent capsules), normalized `a < b`.
    pub self_skip: Vec<(Link, Link)>,
    /// Whether the jaw halves open with the jaw angle in collision checks (`false`: both
    /// halves stay on the tool axis, the scene proposal's single closed-jaw capsule).
    pub jaw_opening: bool,
}

impl Setup {
    /// The description of one arm.
    #[inline]
    pub fn arm(&self, id: ArmId) -> &ArmDescription {
        &self.arms[id.index()]
    }
}

/// A parsed and validated scene file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFile {
    /// Scenario run when none is named (the demo's needle handoff).
    pub default_scenario: String,
    /// Robot descriptions.
    pub setups: Vec<Setup>,
    /// Scenarios.
    pub scenarios: Vec<Scenario>,
}

/// The default scene file shipped with the crate (embedded, so the binary works from any cwd).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../scenes/default.toml");

impl SceneFile {
    /// Parse and validate the shipped default scene.
    pub fn default_scene() -> Result<SceneFile> {
        SceneFile::from_toml_str(DEFAULT_SCENE_TOML)
    }

    /// Parse and validate a scene file from its TOML text.
    ///
    /// # Returns
    /// [`Error::Parse`] for syntax errors and missing, unknown or mistyped keys, and
    /// [`Error::Invalid`] for unacceptable values; both carry the key path.
    pub fn from_toml_str(src: &str) -> Result<SceneFile> {
        let raw: RawFile = toml::from_str(src).map_err(|e| parse_error(src, &e))?;
        validate_file(raw)
    }

    /// Read, parse and validate a scene file.
    pub fn from_path(path: &std::path::Path) -> Result<SceneFile> {
        let src = std::fs::read_to_string(path).map_err(|e| Error::Parse {
            path: String::new(),
            message: format!("cannot read {}: {e}", path.display()),
        })?;
        SceneFile::from_toml_str(&src)
    }

    /// The setup called `name`.
    pub fn setup(&self, name: &str) -> Result<&Setup> {
        self.setups
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| Error::UnknownSetup {
                name: name.to_string(),
                known: self
                    .setups
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// The scenario called `name`.
    pub fn scenario(&self, name: &str) -> Result<&Scenario> {
        self.scenarios
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| Error::UnknownScenario {
                name: name.to_string(),
                known: self
                    .scenarios
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// The setup of the default scenario.
    pub fn default_setup(&self) -> Result<&Setup> {
        let sc = self.scenario(&self.default_scenario)?;
        self.setup(&sc.setup)
    }
}

fn parse_error(src: &str, e: &toml::de::Error) -> Error {
    let message = e.message().trim().to_string();
    let mut path = e
        .span()
        .map(|s| keypath::path_at(src, s.start))
        .unwrap_or_default();
    // serde reports a missing field on the enclosing table: append the field to the path.
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.split('`').next())
    {
        path = if path.is_empty() {
            field.to_string()
        } else {
            format!("{path}.{field}")
        };
    }
    Error::Parse { path, message }
}

// ------------------------------------------------------------------------------------------
// Validation helpers: each takes the key path of the value it checks.
// ------------------------------------------------------------------------------------------

fn invalid(path: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Invalid {
        path: path.into(),
        message: message.into(),
    }
}

fn finite(path: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be a finite number, got {v}")))
    }
}

fn nonneg(path: &str, v: f64) -> Result<f64> {
    finite(path, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be >= 0, got {v}")))
    }
}

fn positive(path: &str, v: f64) -> Result<f64> {
    finite(path, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be > 0, got {v}")))
    }
}

fn in_range(path: &str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    finite(path, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be in [{lo}, {hi}], got {v}")))
    }
}

fn each<const N: usize>(
    path: &str,
    a: &[f64; N],
    f: fn(&str, f64) -> Result<f64>,
) -> Result<[f64; N]> {
    for (i, &v) in a.iter().enumerate() {
        f(&format!("{path}[{i}]"), v)?;
    }
    Ok(*a)
}

fn validate_file(raw: RawFile) -> Result<SceneFile> {
    let mut setups = Vec::with_capacity(raw.setup.len());
    if raw.setup.is_empty() {
        return Err(invalid("setup", "at least one [[setup]] is required"));
    }
    for (i, s) in raw.setup.iter().enumerate() {
        let setup = validate_setup(&format!("setup[{i}]"), s)?;
        if setups.iter().any(|o: &Setup| o.name == setup.name) {
            return Err(invalid(
                format!("setup[{i}].name"),
                format!("duplicate setup name `{}`", setup.name),
            ));
        }
        setups.push(setup);
    }
    let mut scenarios: Vec<Scenario> = Vec::with_capacity(raw.scenario.len());
    for (i, s) in raw.scenario.iter().enumerate() {
        let sc = validate_scenario(&format!("scenario[{i}]"), s, &setups)?;
        if scenarios.iter().any(|o| o.name == sc.name) {
            return Err(invalid(
                format!("scenario[{i}].name"),
                format!("duplicate scenario name `{}`", sc.name),
            ));
        }
        scenarios.push(sc);
    }
    if !scenarios.iter().any(|s| s.name == raw.default_scenario) {
        return Err(invalid(
            "default_scenario",
            format!("no scenario named `{}`", raw.default_scenario),
        ));
    }
    Ok(SceneFile {
        default_scenario: raw.default_scenario,
        setups,
        scenarios,
    })
}

fn validate_setup(p: &str, s: &RawSetup) -> Result<Setup> {
    if s.arm.len() != 2 {
        return Err(invalid(
            format!("{p}.arm"),
            format!(
                "exactly two [[setup.arm]] (needle_arm, gripper_arm) are required, got {}",
                s.arm.len()
            ),
        ));
    }
    let a0 = validate_arm(&format!("{p}.arm[0]"), &s.arm[0])?;
    let a1 = validate_arm(&format!("{p}.arm[1]"), &s.arm[1])?;
    if a0.id == a1.id {
        return Err(invalid(
            format!("{p}.arm[1].name"),
            format!("arm `{}` given twice", a1.id),
        ));
    }
    let arms = if a0.id == ArmId::Needle {
        [a0, a1]
    } else {
        [a1, a0]
    };

    let jp = format!("{p}.jaw");
    let j = &s.jaw;
    let jaw = JawSettings {
        closed: finite(&format!("{jp}.closed"), j.closed)?,
        open: finite(&format!("{jp}.open"), j.open)?,
        hold: finite(&format!("{jp}.hold"), j.hold)?,
        open_before_final_approach: j.open_before_final_approach,
        dwell_after_close: nonneg(&format!("{jp}.dwell_after_close"), j.dwell_after_close)?,
    };
    if !(jaw.closed <= jaw.hold && jaw.hold <= jaw.open) {
        return Err(invalid(jp.clone(), "requires closed <= hold <= open"));
    }
    for arm in &arms {
        for (key, v) in [
            ("closed", jaw.closed),
            ("open", jaw.open),
            ("hold", jaw.hold),
        ] {
            if v < arm.limits.min[4] || v > arm.limits.max[4] {
                return Err(invalid(
                    format!("{jp}.{key}"),
                    format!(
                        "{v} is outside the jaw limits [{}, {}] of {}",
                        arm.limits.min[4], arm.limits.max[4], arm.id
                    ),
                ));
            }
        }
    }

    let np = format!("{p}.needle");
    let n = &s.needle;
    let held_by = ArmId::from_name(&n.held_by).ok_or_else(|| {
        invalid(
            format!("{np}.held_by"),
            format!("unknown arm `{}`", n.held_by),
        )
    })?;
    if n.curl != 1 && n.curl != -1 {
        return Err(invalid(
            format!("{np}.curl"),
            format!("must be +1 or -1, got {}", n.curl),
        ));
    }
    if n.spheres < 2 || n.spheres > MAX_NEEDLE_SPHERES as i64 {
        return Err(invalid(
            format!("{np}.spheres"),
            format!("must be in 2..={MAX_NEEDLE_SPHERES}, got {}", n.spheres),
        ));
    }
    let needle = NeedleDescription {
        held_by,
        radius: positive(&format!("{np}.radius"), n.radius)?,
        arc: in_range(
            &format!("{np}.arc"),
            n.arc,
            f64::MIN_POSITIVE,
            core::f64::consts::TAU,
        )?,
        wire_diameter: positive(&format!("{np}.wire_diameter"), n.wire_diameter)?,
        hold_s: in_range(&format!("{np}.hold_s"), n.hold_s, 0.0, 1.0)?,
        curl: n.curl as f64,
        // Bounded to 2..=64 just above, so the cast is exact.
        spheres: n.spheres as usize,
    };

    let hp = format!("{p}.handoff");
    let h = &s.handoff;
    let handoff = HandoffTolerances {
        grasp_s: in_range(&format!("{hp}.grasp_s"), h.grasp_s, 0.0, 1.0)?,
        pos_tol: positive(&format!("{hp}.pos_tol"), h.pos_tol)?,
        axis_tol_deg: in_range(&format!("{hp}.axis_tol_deg"), h.axis_tol_deg, 0.0, 180.0)?,
        tangent_tol_deg: in_range(
            &format!("{hp}.tangent_tol_deg"),
            h.tangent_tol_deg,
            0.0,
            90.0,
        )?,
        check_orientation: h.check_orientation,
        pregrasp_offset: nonneg(&format!("{hp}.pregrasp_offset"), h.pregrasp_offset)?,
    };

    let cp = format!("{p}.corridor");
    let corridor = Corridor {
        delta: nonneg(&format!("{cp}.delta"), s.corridor.delta)?,
        joint_weights: each(
            &format!("{cp}.joint_weights"),
            &s.corridor.joint_weights,
            positive,
        )?,
    };

    let mut self_skip = Vec::with_capacity(s.collision.self_skip.len());
    for (i, [a, b]) in s.collision.self_skip.iter().enumerate() {
        let kp = format!("{p}.collision.self_skip[{i}]");
        let la = Link::from_name(a)
            .ok_or_else(|| invalid(format!("{kp}[0]"), format!("unknown link `{a}`")))?;
        let lb = Link::from_name(b)
            .ok_or_else(|| invalid(format!("{kp}[1]"), format!("unknown link `{b}`")))?;
        if la == lb {
            return Err(invalid(kp, "a link cannot be paired with itself"));
        }
        self_skip.push(if la < lb { (la, lb) } else { (lb, la) });
    }

    Ok(Setup {
        name: s.name.clone(),
        arms,
        jaw,
        needle,
        handoff,
        corridor,
        self_skip,
        jaw_opening: s.collision.jaw_opening,
    })
}

fn validate_arm(p: &str, a: &RawArm) -> Result<ArmDescription> {
    let id = ArmId::from_name(&a.name).ok_or_else(|| {
        invalid(
            format!("{p}.name"),
            format!(
                "unknown arm `{}` (expected needle_arm or gripper_arm)",
                a.name
            ),
        )
    })?;
    each(&format!("{p}.base_xyz"), &a.base_xyz, finite)?;
    let base_rotation = match (a.base_yaw, a.base_quat_xyzw) {
        (Some(yaw), None) => BaseRotation::Yaw(finite(&format!("{p}.base_yaw"), yaw)?),
        (None, Some(q)) => {
            let kp = format!("{p}.base_quat_xyzw");
            each(&kp, &q, finite)?;
            let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            // The file carries 4 decimals, so the norm is 1 only to ~1e-4; reject real mistakes.
            if (n - 1.0).abs() > 1e-3 {
                return Err(invalid(
                    kp,
                    format!("must be a unit quaternion, norm is {n}"),
                ));
            }
            BaseRotation::Quat([q[0] / n, q[1] / n, q[2] / n, q[3] / n])
        }
        (Some(_), Some(_)) => {
            return Err(invalid(
                format!("{p}.base_yaw"),
                "give either base_yaw or base_quat_xyzw, not both",
            ));
        }
        (None, None) => {
            return Err(Error::Parse {
                path: format!("{p}.base_yaw"),
                message: "missing field `base_yaw` (or `base_quat_xyzw`)".into(),
            });
        }
    };
    let lp = format!("{p}.lengths");
    let l = &a.lengths;
    let lengths = Lengths {
        l1: nonneg(&format!("{lp}.l1"), l.l1)?,
        l2: nonneg(&format!("{lp}.l2"), l.l2)?,
        l3: nonneg(&format!("{lp}.l3"), l.l3)?,
        l4: nonneg(&format!("{lp}.l4"), l.l4)?,
        l5: nonneg(&format!("{lp}.l5"), l.l5)?,
    };
    if lengths.l3 * lengths.l3 + lengths.l4 * lengths.l4 <= 0.0 {
        return Err(invalid(lp, "l3 and l4 cannot both be zero"));
    }
    each(&format!("{p}.joint_offsets"), &a.joint_offsets, finite)?;
    each(&format!("{p}.joint_min"), &a.joint_min, finite)?;
    each(&format!("{p}.joint_max"), &a.joint_max, finite)?;
    for i in 0..5 {
        if a.joint_min[i] > a.joint_max[i] {
            return Err(invalid(
                format!("{p}.joint_min[{i}]"),
                format!(
                    "min {} > max {} (joint_max[{i}])",
                    a.joint_min[i], a.joint_max[i]
                ),
            ));
        }
    }
    let limits = JointLimits {
        min: a.joint_min,
        max: a.joint_max,
        vmax: each(&format!("{p}.vmax"), &a.vmax, positive)?,
        amax: each(&format!("{p}.amax"), &a.amax, positive)?,
        jmax: each(&format!("{p}.jmax"), &a.jmax, positive)?,
    };
    let tp = format!("{p}.tool_tip");
    each(&tp, &a.tool_tip, finite)?;
    let tip_len = a.tool_tip.iter().map(|c| c * c).sum::<f64>().sqrt();
    let jaw_length = positive(&format!("{p}.jaw_length"), a.jaw_length)?;
    if jaw_length >= tip_len {
        return Err(invalid(
            format!("{p}.jaw_length"),
            format!("{jaw_length} must be shorter than |tool_tip| = {tip_len}"),
        ));
    }
    // The jaws open in the plane of the tool axis and y6; it must not be parallel to y6.
    let axial_y = a.tool_tip[1] / tip_len;
    if axial_y.abs() > 0.99 {
        return Err(invalid(
            tp,
            "the tool axis (o6 -> tool_tip) must not be parallel to y6",
        ));
    }
    let capsule_radii = each(&format!("{p}.capsule_radii"), &a.capsule_radii, nonneg)?;
    Ok(ArmDescription {
        id,
        base_xyz: a.base_xyz,
        base_rotation,
        lengths,
        joint_offsets: a.joint_offsets,
        limits,
        tool_tip: a.tool_tip,
        jaw_length,
        capsule_radii,
    })
}

fn check_joints(path: &str, q: &[f64; 5], arm: &ArmDescription) -> Result<[f64; 5]> {
    each(path, q, finite)?;
    for i in 0..5 {
        if q[i] < arm.limits.min[i] || q[i] > arm.limits.max[i] {
            return Err(invalid(
                format!("{path}[{i}]"),
                format!(
                    "{} is outside the limits [{}, {}] of {}",
                    q[i], arm.limits.min[i], arm.limits.max[i], arm.id
                ),
            ));
        }
    }
    Ok(*q)
}

fn validate_scenario(p: &str, s: &RawScenario, setups: &[Setup]) -> Result<Scenario> {
    let setup = setups
        .iter()
        .find(|x| x.name == s.setup)
        .ok_or_else(|| invalid(format!("{p}.setup"), format!("unknown setup `{}`", s.setup)))?;
    let moving_arm = ArmId::from_name(&s.moving_arm).ok_or_else(|| {
        invalid(
            format!("{p}.moving_arm"),
            format!("unknown arm `{}`", s.moving_arm),
        )
    })?;
    let moving = setup.arm(moving_arm);
    let fixed = setup.arm(moving_arm.other());
    let static_joints = check_joints(&format!("{p}.static_joints"), &s.static_joints, fixed)?;
    let start = check_joints(&format!("{p}.start"), &s.start, moving)?;
    let goal = match (s.goal, s.goal_jaw, s.expected_goal) {
        (Some(g), None, None) => {
            ScenarioGoal::Joints(check_joints(&format!("{p}.goal"), &g, moving)?)
        }
        (None, Some(jaw), expected) => {
            let jaw = finite(&format!("{p}.goal_jaw"), jaw)?;
            if jaw < moving.limits.min[4] || jaw > moving.limits.max[4] {
                return Err(invalid(
                    format!("{p}.goal_jaw"),
                    format!("{jaw} is outside the jaw limits of {moving_arm}"),
                ));
            }
            let expected = match expected {
                Some(e) => Some(check_joints(&format!("{p}.expected_goal"), &e, moving)?),
                None => None,
            };
            ScenarioGoal::Handoff { jaw, expected }
        }
        (None, None, _) => {
            return Err(Error::Parse {
                path: format!("{p}.goal"),
                message: "missing field `goal` (or `goal_jaw` for a handoff goal)".into(),
            });
        }
        (Some(_), _, _) => {
            return Err(invalid(
                format!("{p}.goal"),
                "give either `goal` or `goal_jaw`/`expected_goal`, not both",
            ));
        }
    };
    let op = format!("{p}.scene");
    let mut spheres = Vec::with_capacity(s.scene.spheres.len());
    for (i, sp) in s.scene.spheres.iter().enumerate() {
        let kp = format!("{op}.spheres[{i}]");
        each(&format!("{kp}.center"), &sp.center, finite)?;
        spheres.push(Sphere {
            name: sp.name.clone(),
            center: sp.center,
            radius: nonneg(&format!("{kp}.radius"), sp.radius)?,
        });
    }
    let obstacles = Obstacles {
        floor_z: finite(&format!("{op}.floor_z"), s.scene.floor_z)?,
        needle_margin: nonneg(&format!("{op}.needle_margin"), s.scene.needle_margin)?,
        spheres,
    };
    Ok(Scenario {
        name: s.name.clone(),
        setup: s.setup.clone(),
        moving_arm,
        static_joints,
        start,
        goal,
        expect_blocked: s.expect_blocked,
        obstacles,
    })
}
