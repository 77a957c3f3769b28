//! Plots of a recording as SVG: joints against their limits, the jaws, the tool-tip paths
//! among the obstacles and the needle, and the handoff moment.
//!
//! # The plots
//! - `<arm>_joints.svg` per arm: for `t1, t2, t3, d` the setpoint position (and the measured
//!   one), velocity, acceleration and jerk against time, with the position limits and
//!   `±vmax`, `±amax`, `±jmax` dashed in red. Jerk is the finite difference of the setpoint
//!   acceleration over the nominal tick times, `(a_k - a_{k-1}) / (t_k - t_{k-1})`.
//! - `jaw.svg`: both jaws' setpoint and measured opening with their limits, and the jaw
//!   events.
//! - `tool_path.svg`: both arms' tool-tip paths (FK of the setpoints) in the xy, xz and yz
//!   projections with equal scales, the scenario's spheres (solid) with their needle margin
//!   (dashed), the needle arc at the handoff moment and the handoff point.
//! - The handoff moment (the `NeedleTransferred` event, else the gripper's `JawClosed`) is a
//!   vertical line in every time plot.
//!
//! Long series are thinned to the minimum and maximum of each of 1500 buckets, so spikes
//! survive and a 10 s recording stays a few hundred kB per file.

pub mod svg;

use std::path::{Path as FsPath, PathBuf};

use shm_types::{ArmState, EventKind, JAW};

use crate::description::{SceneFile, Setup};
use crate::error::{Error, Result};
use crate::hash::robot_hash;
use crate::ids::ArmId;
use crate::metric::joint_limits;
use crate::needle::NeedleModel;
use crate::recording::Recording;
use crate::robot::Robot;
use crate::scene::Scenario;
use svg::{HANDOFF, LIMIT, PALETTE, Panel, Svg, decimate, range_of};

const BUCKETS: usize = 1500;

/// One column of the joint plots: its quantity, its series and its limit lines.
type Column<'a> = (&'static str, Vec<&'a [(f64, f64)]>, Vec<f64>);
const JOINT_NAMES: [&str; 4] = ["t1 (rad)", "t2 (rad)", "t3 (rad)", "d (m)"];

/// The world a recording was made in, as far as the plots need it.
#[derive(Debug, Clone)]
pub struct PlotWorld {
    /// The robot.
    pub setup: Setup,
    /// The scenario, when the recording names one the scene file knows.
    pub scenario: Option<Scenario>,
}

impl PlotWorld {
    /// Picks the setup whose robot hash the recording's paths carry (else the metadata's
    /// `setup`, else `fallback`), and the paths' scenario.
    pub fn for_recording(rec: &Recording, scene: &SceneFile, fallback: &Setup) -> PlotWorld {
        let by_hash = rec
            .paths()
            .find_map(|p| scene.setups.iter().find(|s| robot_hash(s) == p.robot_hash));
        let by_name = rec
            .metadata
            .get("setup")
            .and_then(|n| scene.setups.iter().find(|s| &s.name == n));
        let setup = by_hash.or(by_name).unwrap_or(fallback).clone();
        let scenario = rec
            .paths()
            .find_map(|p| p.scenario.as_str().and_then(|n| scene.scenario(n).ok()))
            .or_else(|| {
                rec.metadata
                    .get("scenario")
                    .and_then(|n| scene.scenario(n).ok())
            })
            .cloned();
        PlotWorld { setup, scenario }
    }
}

/// What [`write_plots`] wrote.
#[derive(Debug, Clone)]
pub struct PlotReport {
    /// The files, in the order written.
    pub files: Vec<PathBuf>,
    /// States plotted.
    pub states: usize,
    /// The handoff moment in s from the first state, if there was one.
    pub handoff_s: Option<f64>,
}

/// One time series per arm and joint quantity.
struct Series {
    t: Vec<f64>,
    states: Vec<ArmState>,
}

fn write(path: &FsPath, svg: Svg) -> Result<()> {
    std::fs::write(path, svg.finish()).map_err(|e| Error::Recording {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Writes every plot of `rec` into `dir`.
///
/// # Returns
/// The files and the handoff moment; an error when the recording has no `ArmState`.
pub fn write_plots(rec: &Recording, world: &PlotWorld, dir: &FsPath) -> Result<PlotReport> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Recording {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut states: Vec<ArmState> = rec.arm_states().copied().collect();
    states.sort_by_key(|s| s.tick);
    states.dedup_by_key(|s| s.tick);
    if states.len() < 2 {
        return Err(Error::Recording {
            path: dir.display().to_string(),
            message: "the recording has fewer than 2 ArmState messages: nothing to plot".into(),
        });
    }
    let t0 = states[0].t_nominal_ns;
    let t: Vec<f64> = states
        .iter()
        .map(|s| s.t_nominal_ns.saturating_sub(t0) as f64 / 1e9)
        .collect();
    let event_s = |kind: EventKind, arm: Option<ArmId>| {
        rec.events()
            .filter(|e| e.kind == kind.tag())
            .filter(|e| arm.is_none_or(|a| e.arm == u32::from(a.tag())))
            .map(|e| e.t_ns.saturating_sub(t0) as f64 / 1e9)
            .next()
    };
    let handoff_s = event_s(EventKind::NeedleTransferred, None)
        .or_else(|| event_s(EventKind::JawClosed, Some(ArmId::Gripper)));
    let series = Series { t, states };
    let mut files = Vec::new();
    for arm in ArmId::ALL {
        let p = dir.join(format!("{}_joints.svg", arm.name()));
        write(&p, joints_svg(&series, world, arm, handoff_s))?;
        files.push(p);
    }
    let jaw_events: Vec<(f64, String)> = rec
        .events()
        .filter(|e| {
            [
                EventKind::JawClosed.tag(),
                EventKind::JawOpened.tag(),
                EventKind::NeedleTransferred.tag(),
            ]
            .contains(&e.kind)
        })
        .map(|e| {
            let name = match EventKind::from_tag(shm_types::Field::new("kind"), e.kind) {
                Ok(EventKind::JawClosed) => "closed",
                Ok(EventKind::JawOpened) => "opened",
                _ => "transferred",
            };
            let arm = match e.arm {
                0 => "needle ",
                1 => "gripper ",
                _ => "",
            };
            (
                e.t_ns.saturating_sub(t0) as f64 / 1e9,
                format!("{arm}{name}"),
            )
        })
        .collect();
    let p = dir.join("jaw.svg");
    write(&p, jaw_svg(&series, world, &jaw_events, handoff_s))?;
    files.push(p);
    let p = dir.join("tool_path.svg");
    let handoff_tick = handoff_s.and_then(|h| series.t.iter().position(|&t| t >= h));
    write(&p, tool_path_svg(&series, world, handoff_tick))?;
    files.push(p);
    Ok(PlotReport {
        files,
        states: series.states.len(),
        handoff_s,
    })
}

fn joints_svg(s: &Series, world: &PlotWorld, arm: ArmId, handoff: Option<f64>) -> Svg {
    let lim = joint_limits(&world.setup)[arm.index()];
    let (pw, ph, mx, my) = (300.0, 170.0, 80.0, 60.0);
    let mut svg = Svg::new(mx + 4.0 * (pw + mx), my + 4.0 * (ph + my));
    svg.text(
        14.0,
        20.0,
        14.0,
        "start",
        &format!(
            "{}: setpoint position, velocity, acceleration and jerk against the limits (setup {})",
            arm.name(),
            world.setup.name
        ),
    );
    let a = arm.index();
    let xr = (s.t[0], *s.t.last().unwrap_or(&1.0));
    for j in 0..4 {
        let p: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].setpoint_p[j]))
                .collect();
        let pm: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].measured_p[j]))
                .collect();
        let v: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].setpoint_v[j]))
                .collect();
        let acc: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].setpoint_a[j]))
                .collect();
        let jerk: Vec<(f64, f64)> = acc
            .windows(2)
            .filter(|w| w[1].0 > w[0].0)
            .map(|w| (w[1].0, (w[1].1 - w[0].1) / (w[1].0 - w[0].0)))
            .collect();
        let columns: [Column; 4] = [
            ("position", vec![&p, &pm], vec![lim.min[j], lim.max[j]]),
            ("velocity", vec![&v], vec![-lim.vmax[j], lim.vmax[j]]),
            ("acceleration", vec![&acc], vec![-lim.amax[j], lim.amax[j]]),
            ("jerk", vec![&jerk], vec![-lim.jmax[j], lim.jmax[j]]),
        ];
        for (c, (what, data, limits)) in columns.iter().enumerate() {
            let values = data.iter().flat_map(|d| d.iter().map(|p| p.1));
            let mut yr = range_of(values.chain(limits.iter().copied().filter(|l| l.abs() < 1e6)));
            // Keep the limits in view but do not squash a small signal to nothing: a
            // limit far outside the data is drawn only if within 3x the data's span.
            let data_r = range_of(data.iter().flat_map(|d| d.iter().map(|p| p.1)));
            let span = (data_r.1 - data_r.0).max(1e-9);
            yr = (
                yr.0.max(data_r.0 - 3.0 * span),
                yr.1.min(data_r.1 + 3.0 * span),
            );
            let panel = Panel {
                x: mx + c as f64 * (pw + mx),
                y: my + j as f64 * (ph + my),
                w: pw,
                h: ph,
                xr,
                yr,
            };
            let unit = match (j, c) {
                (3, 0) => "m",
                (3, 1) => "m/s",
                (3, 2) => "m/s^2",
                (3, _) => "m/s^3",
                (_, 0) => "rad",
                (_, 1) => "rad/s",
                (_, 2) => "rad/s^2",
                _ => "rad/s^3",
            };
            panel.axes(
                &mut svg,
                &format!(
                    "{} {what}",
                    &JOINT_NAMES[j][..JOINT_NAMES[j].find(' ').unwrap_or(0)]
                ),
                "t (s)",
                unit,
            );
            for l in limits {
                panel.hline(&mut svg, *l, LIMIT);
            }
            for (k, d) in data.iter().enumerate() {
                let colour = if k == 0 { PALETTE[0] } else { PALETTE[1] };
                panel.polyline(
                    &mut svg,
                    &decimate(d, BUCKETS),
                    colour,
                    if k == 0 { 1.4 } else { 0.8 },
                    false,
                );
            }
            if let Some(h) = handoff {
                panel.vline(&mut svg, h, HANDOFF, "handoff");
            }
            if c == 0 && j == 0 {
                panel.legend(
                    &mut svg,
                    &[
                        (PALETTE[0], "setpoint"),
                        (PALETTE[1], "measured"),
                        (LIMIT, "limits"),
                    ],
                );
            }
        }
    }
    svg
}

fn jaw_svg(s: &Series, world: &PlotWorld, events: &[(f64, String)], handoff: Option<f64>) -> Svg {
    let lims = joint_limits(&world.setup);
    let (pw, ph, mx, my) = (900.0, 200.0, 80.0, 60.0);
    let mut svg = Svg::new(pw + 2.0 * mx, my + 2.0 * (ph + my));
    svg.text(
        14.0,
        20.0,
        14.0,
        "start",
        "jaw opening (rad): setpoint and measured, with the limits and the jaw events",
    );
    let xr = (s.t[0], *s.t.last().unwrap_or(&1.0));
    for arm in ArmId::ALL {
        let a = arm.index();
        let sp: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].setpoint_p[JAW]))
                .collect();
        let me: Vec<(f64, f64)> =
            s.t.iter()
                .zip(&s.states)
                .map(|(t, m)| (*t, m.arms[a].measured_p[JAW]))
                .collect();
        let (lo, hi) = (lims[a].min[JAW], lims[a].max[JAW]);
        let panel = Panel {
            x: mx,
            y: my + a as f64 * (ph + my),
            w: pw,
            h: ph,
            xr,
            yr: range_of(sp.iter().chain(&me).map(|p| p.1).chain([lo, hi])),
        };
        panel.axes(&mut svg, &format!("{} jaw", arm.name()), "t (s)", "rad");
        panel.hline(&mut svg, lo, LIMIT);
        panel.hline(&mut svg, hi, LIMIT);
        panel.polyline(&mut svg, &decimate(&sp, BUCKETS), PALETTE[0], 1.4, false);
        panel.polyline(&mut svg, &decimate(&me, BUCKETS), PALETTE[1], 0.8, false);
        for (t, name) in events {
            panel.vline(&mut svg, *t, PALETTE[3], name);
        }
        if let Some(h) = handoff {
            panel.vline(&mut svg, h, HANDOFF, "");
        }
        panel.legend(
            &mut svg,
            &[
                (PALETTE[0], "setpoint"),
                (PALETTE[1], "measured"),
                (LIMIT, "limits"),
            ],
        );
    }
    svg
}

fn tool_path_svg(s: &Series, world: &PlotWorld, handoff: Option<usize>) -> Svg {
    let robot = Robot::new(&world.setup);
    let stride = (s.states.len() / 3000).max(1);
    let mut paths: [Vec<[f64; 3]>; 2] = [Vec::new(), Vec::new()];
    for (k, m) in s.states.iter().enumerate() {
        if k % stride != 0 && k + 1 != s.states.len() {
            continue;
        }
        for arm in ArmId::ALL {
            let p = robot
                .arm(arm)
                .tool_pose(&m.arms[arm.index()].setpoint_p)
                .pos;
            paths[arm.index()].push([p.x, p.y, p.z]);
        }
    }
    // The needle at the handoff moment (else at the end), carried by the needle arm's grasp.
    let needle = NeedleModel::new(&world.setup.needle);
    let at = handoff.unwrap_or(s.states.len() - 1);
    let holder = world.setup.needle.held_by;
    let tool = robot
        .arm(holder)
        .tool_pose(&s.states[at].arms[holder.index()].setpoint_p);
    let pose = needle.world_pose(&needle.initial_placement(), &tool);
    let arc: Vec<[f64; 3]> = (0..=40)
        .map(|i| {
            let p = pose.point(&needle.point_local(i as f64 / 40.0));
            [p.x, p.y, p.z]
        })
        .collect();
    let grip = robot
        .arm(ArmId::Gripper)
        .tool_pose(&s.states[at].arms[ArmId::Gripper.index()].setpoint_p)
        .pos;
    let spheres: Vec<([f64; 3], f64, f64)> = world
        .scenario
        .as_ref()
        .map(|sc| {
            sc.obstacles
                .spheres
                .iter()
                .map(|o| (o.center, o.radius, o.radius + sc.obstacles.needle_margin))
                .collect()
        })
        .unwrap_or_default();

    let size = 380.0;
    let (mx, my) = (80.0, 70.0);
    let mut svg = Svg::new(mx + 3.0 * (size + mx), my + size + 70.0);
    let scen = world
        .scenario
        .as_ref()
        .map_or("no scenario", |s| s.name.as_str());
    svg.text(14.0, 20.0, 14.0, "start", &format!(
        "tool-tip paths (setpoint FK), scenario {scen}: spheres with their needle margin, the needle and the gripper tip at the {}",
        if handoff.is_some() { "handoff" } else { "end" }
    ));
    for (c, (ax, ay, name)) in [(0usize, 1usize, "xy"), (0, 2, "xz"), (1, 2, "yz")]
        .into_iter()
        .enumerate()
    {
        let pts = paths.iter().flatten().chain(&arc);
        let xs = range_of(
            pts.clone()
                .map(|p| p[ax])
                .chain(spheres.iter().flat_map(|s| [s.0[ax] - s.2, s.0[ax] + s.2])),
        );
        let ys = range_of(
            pts.map(|p| p[ay])
                .chain(spheres.iter().flat_map(|s| [s.0[ay] - s.2, s.0[ay] + s.2])),
        );
        // Equal scales, so circles are circles.
        let half = 0.5 * (xs.1 - xs.0).max(ys.1 - ys.0);
        let (cx, cy) = (0.5 * (xs.0 + xs.1), 0.5 * (ys.0 + ys.1));
        let panel = Panel {
            x: mx + c as f64 * (size + mx),
            y: my,
            w: size,
            h: size,
            xr: (cx - half, cx + half),
            yr: (cy - half, cy + half),
        };
        let axn = ["x (m)", "y (m)", "z (m)"];
        panel.axes(&mut svg, name, axn[ax], axn[ay]);
        for (centre, r, inflated) in &spheres {
            panel.circle(&mut svg, (centre[ax], centre[ay]), *r, "#555", "#ddd");
            let rp = inflated / (panel.xr.1 - panel.xr.0) * panel.w;
            svg_dashed_circle(&mut svg, &panel, (centre[ax], centre[ay]), rp);
        }
        for arm in ArmId::ALL {
            let p: Vec<(f64, f64)> = paths[arm.index()].iter().map(|q| (q[ax], q[ay])).collect();
            panel.polyline(&mut svg, &p, PALETTE[arm.index()], 1.4, false);
            if let Some(first) = p.first() {
                panel.circle(
                    &mut svg,
                    *first,
                    half * 0.012,
                    PALETTE[arm.index()],
                    "white",
                );
            }
        }
        let a: Vec<(f64, f64)> = arc.iter().map(|q| (q[ax], q[ay])).collect();
        panel.polyline(&mut svg, &a, "#000", 2.0, false);
        panel.circle(
            &mut svg,
            (grip[ax], grip[ay]),
            half * 0.015,
            HANDOFF,
            HANDOFF,
        );
        if c == 0 {
            panel.legend(
                &mut svg,
                &[
                    (PALETTE[0], "needle_arm tip"),
                    (PALETTE[1], "gripper_arm tip"),
                    ("#000", "needle"),
                    (HANDOFF, "gripper tip at handoff"),
                ],
            );
        }
    }
    svg
}

fn svg_dashed_circle(svg: &mut Svg, panel: &Panel, c: (f64, f64), rp: f64) {
    // Drawn as a 48-gon polyline so it reuses the panel's dash style.
    let r = rp / panel.w * (panel.xr.1 - panel.xr.0);
    let pts: Vec<(f64, f64)> = (0..=48)
        .map(|i| {
            let a = i as f64 / 48.0 * std::f64::consts::TAU;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect();
    panel.polyline(svg, &pts, "#555", 0.8, true);
}
