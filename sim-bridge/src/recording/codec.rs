//! Lossless JSON encoding of the recorded wire messages, and its JSON Schemas.
//!
//! # Behavior
//! - Every field of the payload is written, padding (`reserved`) included, so that decoding
//!   the JSON gives back the same bytes: replay republishes exactly what was recorded.
//! - Finite floats are JSON numbers (`serde_json`'s `float_roundtrip` writes the shortest
//!   text that parses back to the same bits, and keeps `-0.0`). Non-finite floats, which
//!   JSON lacks, are strings: `"NaN"`, `"Infinity"`, `"-Infinity"`, or `"NaN:0x…"` for a
//!   NaN whose bits are not the canonical ones.
//! - 64-bit identifiers drawn at random (`run_id`, `controller_run_id`, `robot_hash`) are
//!   hex strings (`"0x00ab…"`): JavaScript viewers such as Foxglove read JSON numbers as
//!   doubles and would round them. Counters and stamps (`seq`, `tick`, `stamp_ns`) stay
//!   numbers; they stay below 2^53 for about 104 days of uptime.
//! - Text fields are strings when they are valid wire text, else arrays of their bytes.
//! - `Path::waypoints` and `Path::steps` are written up to the last row that is in use or
//!   not all zero bits; decoding fills the rest with zeros, which is what was sent.

use serde_json::{Map, Value, json};
use shm_types::{
    ArmState, ArmTickState, Event, Header, LoopStats, MAX_STEPS, MAX_WAYPOINTS, N_ARMS, Path,
    Percentiles, Step, Text,
};

use crate::error::{Error, Result};

// ---------------------------------------------------------------------------------------
// Scalars.
// ---------------------------------------------------------------------------------------

/// A float as JSON: a number when finite, else a string (see the module docs).
pub fn f64_json(x: f64) -> Value {
    if x.is_finite() {
        // `Number::from_f64` only refuses non-finite values.
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    } else if x.is_nan() {
        if x.to_bits() == f64::NAN.to_bits() {
            Value::String("NaN".into())
        } else {
            Value::String(format!("NaN:0x{:016x}", x.to_bits()))
        }
    } else if x > 0.0 {
        Value::String("Infinity".into())
    } else {
        Value::String("-Infinity".into())
    }
}

fn bad(path: &str, what: &str) -> Error {
    Error::Recording {
        path: path.to_owned(),
        message: what.to_owned(),
    }
}

fn get<'a>(v: &'a Value, key: &str, path: &str) -> Result<&'a Value> {
    v.get(key)
        .ok_or_else(|| bad(&format!("{path}.{key}"), "missing"))
}

fn f64_from(v: &Value, path: &str) -> Result<f64> {
    match v {
        Value::Number(n) => n.as_f64().ok_or_else(|| bad(path, "not a float")),
        Value::String(s) => match s.as_str() {
            "NaN" => Ok(f64::NAN),
            "Infinity" => Ok(f64::INFINITY),
            "-Infinity" => Ok(f64::NEG_INFINITY),
            other => other
                .strip_prefix("NaN:0x")
                .and_then(|h| u64::from_str_radix(h, 16).ok())
                .map(f64::from_bits)
                .ok_or_else(|| bad(path, "not a float")),
        },
        _ => Err(bad(path, "not a float")),
    }
}

fn f64_at(v: &Value, key: &str, path: &str) -> Result<f64> {
    f64_from(get(v, key, path)?, &format!("{path}.{key}"))
}

fn u64_at(v: &Value, key: &str, path: &str) -> Result<u64> {
    get(v, key, path)?
        .as_u64()
        .ok_or_else(|| bad(&format!("{path}.{key}"), "not an unsigned integer"))
}

fn u32_at(v: &Value, key: &str, path: &str) -> Result<u32> {
    u32::try_from(u64_at(v, key, path)?)
        .map_err(|_| bad(&format!("{path}.{key}"), "does not fit in 32 bits"))
}

/// A random 64-bit identifier as a hex string.
pub fn id_json(x: u64) -> Value {
    Value::String(format!("0x{x:016x}"))
}

fn id_at(v: &Value, key: &str, path: &str) -> Result<u64> {
    get(v, key, path)?
        .as_str()
        .and_then(|s| s.strip_prefix("0x"))
        .and_then(|h| u64::from_str_radix(h, 16).ok())
        .ok_or_else(|| bad(&format!("{path}.{key}"), "not a 0x hex identifier"))
}

fn floats_json(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| f64_json(x)).collect())
}

fn floats_into(v: &Value, out: &mut [f64], path: &str) -> Result<()> {
    let a = v.as_array().ok_or_else(|| bad(path, "not an array"))?;
    if a.len() != out.len() {
        return Err(bad(
            path,
            &format!("has {} entries, expected {}", a.len(), out.len()),
        ));
    }
    for (i, (o, x)) in out.iter_mut().zip(a).enumerate() {
        *o = f64_from(x, &format!("{path}[{i}]"))?;
    }
    Ok(())
}

fn text_json<const N: usize>(t: &Text<N>) -> Value {
    match t.as_str() {
        Some(s) => Value::String(s.to_owned()),
        None => Value::Array(t.bytes.iter().map(|&b| json!(b)).collect()),
    }
}

fn text_from<const N: usize>(v: &Value, path: &str) -> Result<Text<N>> {
    match v {
        Value::String(s) if s.len() <= N => Ok(Text::from_str_truncated(s)),
        Value::Array(a) if a.len() == N => {
            let mut t = Text::<N>::default();
            for (i, (b, x)) in t.bytes.iter_mut().zip(a).enumerate() {
                *b = x
                    .as_u64()
                    .and_then(|x| u8::try_from(x).ok())
                    .ok_or_else(|| bad(&format!("{path}[{i}]"), "not a byte"))?;
            }
            Ok(t)
        }
        _ => Err(bad(path, &format!("not a text of at most {N} bytes"))),
    }
}

fn header_json(h: &Header) -> Value {
    json!({ "run_id": id_json(h.run_id), "seq": h.seq, "stamp_ns": h.stamp_ns })
}

fn header_from(v: &Value, path: &str) -> Result<Header> {
    let p = format!("{path}.header");
    let h = get(v, "header", path)?;
    Ok(Header {
        run_id: id_at(h, "run_id", &p)?,
        seq: u64_at(h, "seq", &p)?,
        stamp_ns: u64_at(h, "stamp_ns", &p)?,
    })
}

// ---------------------------------------------------------------------------------------
// Messages.
// ---------------------------------------------------------------------------------------

const ARM_VECTORS: [&str; 7] = [
    "measured_p",
    "measured_v",
    "measured_a",
    "setpoint_p",
    "setpoint_v",
    "setpoint_a",
    "rest_p",
];

fn arm_vectors(a: &ArmTickState) -> [&[f64; 5]; 7] {
    [
        &a.measured_p,
        &a.measured_v,
        &a.measured_a,
        &a.setpoint_p,
        &a.setpoint_v,
        &a.setpoint_a,
        &a.rest_p,
    ]
}

fn arm_vectors_mut(a: &mut ArmTickState) -> [&mut [f64; 5]; 7] {
    [
        &mut a.measured_p,
        &mut a.measured_v,
        &mut a.measured_a,
        &mut a.setpoint_p,
        &mut a.setpoint_v,
        &mut a.setpoint_a,
        &mut a.rest_p,
    ]
}

/// `ArmState` as JSON.
pub fn arm_state_json(m: &ArmState) -> Value {
    let arms: Vec<Value> = m
        .arms
        .iter()
        .map(|a| {
            let mut o = Map::new();
            for (name, v) in ARM_VECTORS.iter().zip(arm_vectors(a)) {
                o.insert((*name).to_owned(), floats_json(v));
            }
            o.insert("operating_state".into(), json!(a.operating_state));
            o.insert("reserved".into(), json!(a.reserved));
            Value::Object(o)
        })
        .collect();
    json!({
        "header": header_json(&m.header),
        "tick": m.tick,
        "t_nominal_ns": m.t_nominal_ns,
        "path_id": m.path_id,
        "request_id": m.request_id,
        "path_time_s": f64_json(m.path_time_s),
        "path_remaining_s": f64_json(m.path_remaining_s),
        "step": m.step,
        "needle_holder": m.needle_holder,
        "arms": arms,
    })
}

/// `ArmState` from its JSON.
pub fn arm_state_from(v: &Value) -> Result<ArmState> {
    let p = "ArmState";
    let mut m: ArmState = shm_types::zeroed();
    m.header = header_from(v, p)?;
    m.tick = u64_at(v, "tick", p)?;
    m.t_nominal_ns = u64_at(v, "t_nominal_ns", p)?;
    m.path_id = u64_at(v, "path_id", p)?;
    m.request_id = u64_at(v, "request_id", p)?;
    m.path_time_s = f64_at(v, "path_time_s", p)?;
    m.path_remaining_s = f64_at(v, "path_remaining_s", p)?;
    m.step = u32_at(v, "step", p)?;
    m.needle_holder = u32_at(v, "needle_holder", p)?;
    let arms = get(v, "arms", p)?
        .as_array()
        .filter(|a| a.len() == N_ARMS)
        .ok_or_else(|| bad("ArmState.arms", "not an array of 2 arms"))?;
    for (i, (dst, src)) in m.arms.iter_mut().zip(arms).enumerate() {
        let ap = format!("ArmState.arms[{i}]");
        dst.operating_state = u32_at(src, "operating_state", &ap)?;
        dst.reserved = u32_at(src, "reserved", &ap)?;
        for (name, out) in ARM_VECTORS.iter().zip(arm_vectors_mut(dst)) {
            floats_into(get(src, name, &ap)?, out, &format!("{ap}.{name}"))?;
        }
    }
    Ok(m)
}

/// `Event` as JSON.
pub fn event_json(m: &Event) -> Value {
    json!({
        "header": header_json(&m.header),
        "path_id": m.path_id,
        "request_id": m.request_id,
        "tick": m.tick,
        "t_ns": m.t_ns,
        "value": f64_json(m.value),
        "limit": f64_json(m.limit),
        "kind": m.kind,
        "step": m.step,
        "arm": m.arm,
        "reason": m.reason,
        "detail": text_json(&m.detail),
    })
}

/// `Event` from its JSON.
pub fn event_from(v: &Value) -> Result<Event> {
    let p = "Event";
    let mut m: Event = shm_types::zeroed();
    m.header = header_from(v, p)?;
    m.path_id = u64_at(v, "path_id", p)?;
    m.request_id = u64_at(v, "request_id", p)?;
    m.tick = u64_at(v, "tick", p)?;
    m.t_ns = u64_at(v, "t_ns", p)?;
    m.value = f64_at(v, "value", p)?;
    m.limit = f64_at(v, "limit", p)?;
    m.kind = u32_at(v, "kind", p)?;
    m.step = u32_at(v, "step", p)?;
    m.arm = u32_at(v, "arm", p)?;
    m.reason = u32_at(v, "reason", p)?;
    m.detail = text_from(get(v, "detail", p)?, "Event.detail")?;
    Ok(m)
}

fn step_is_zero(s: &Step) -> bool {
    s.kind == 0
        && s.arm_mask == 0
        && s.first == 0
        && s.count == 0
        && s.jaw_arm == 0
        && s.contacts == 0
        && s.jaw_target.to_bits() == 0
        && s.dwell_s.to_bits() == 0
}

/// `Path` as JSON.
pub fn path_json(m: &Path) -> Value {
    let n_steps = (m.n_steps as usize).min(MAX_STEPS);
    let steps_end = m
        .steps
        .iter()
        .rposition(|s| !step_is_zero(s))
        .map_or(0, |i| i + 1)
        .max(n_steps);
    let n_wp = (m.n_waypoints as usize).min(MAX_WAYPOINTS);
    let wp_end = m
        .waypoints
        .iter()
        .rposition(|w| w.iter().any(|x| x.to_bits() != 0))
        .map_or(0, |i| i + 1)
        .max(n_wp);
    let steps: Vec<Value> = m.steps[..steps_end]
        .iter()
        .map(|s| {
            json!({
                "kind": s.kind, "arm_mask": s.arm_mask, "first": s.first, "count": s.count,
                "jaw_arm": s.jaw_arm, "contacts": s.contacts,
                "jaw_target": f64_json(s.jaw_target), "dwell_s": f64_json(s.dwell_s),
            })
        })
        .collect();
    let waypoints: Vec<Value> = m.waypoints[..wp_end]
        .iter()
        .map(|w| floats_json(w))
        .collect();
    json!({
        "header": header_json(&m.header),
        "path_id": m.path_id,
        "request_id": m.request_id,
        "controller_run_id": id_json(m.controller_run_id),
        "planned_from_tick": m.planned_from_tick,
        "robot_hash": id_json(m.robot_hash),
        "scenario": text_json(&m.scenario),
        "n_steps": m.n_steps,
        "n_waypoints": m.n_waypoints,
        "steps": steps,
        "waypoints": waypoints,
    })
}

/// `Path` from its JSON (boxed: 21 kB).
pub fn path_from(v: &Value) -> Result<Box<Path>> {
    let p = "Path";
    let mut m: Box<Path> = Box::new(shm_types::zeroed());
    m.header = header_from(v, p)?;
    m.path_id = u64_at(v, "path_id", p)?;
    m.request_id = u64_at(v, "request_id", p)?;
    m.controller_run_id = id_at(v, "controller_run_id", p)?;
    m.planned_from_tick = u64_at(v, "planned_from_tick", p)?;
    m.robot_hash = id_at(v, "robot_hash", p)?;
    m.scenario = text_from(get(v, "scenario", p)?, "Path.scenario")?;
    m.n_steps = u32_at(v, "n_steps", p)?;
    m.n_waypoints = u32_at(v, "n_waypoints", p)?;
    let steps = get(v, "steps", p)?
        .as_array()
        .filter(|a| a.len() <= MAX_STEPS)
        .ok_or_else(|| bad("Path.steps", "not an array of at most 16 steps"))?;
    for (i, (dst, s)) in m.steps.iter_mut().zip(steps).enumerate() {
        let sp = format!("Path.steps[{i}]");
        *dst = Step {
            kind: u32_at(s, "kind", &sp)?,
            arm_mask: u32_at(s, "arm_mask", &sp)?,
            first: u32_at(s, "first", &sp)?,
            count: u32_at(s, "count", &sp)?,
            jaw_arm: u32_at(s, "jaw_arm", &sp)?,
            contacts: u32_at(s, "contacts", &sp)?,
            jaw_target: f64_at(s, "jaw_target", &sp)?,
            dwell_s: f64_at(s, "dwell_s", &sp)?,
        };
    }
    let wps = get(v, "waypoints", p)?
        .as_array()
        .filter(|a| a.len() <= MAX_WAYPOINTS)
        .ok_or_else(|| bad("Path.waypoints", "not an array of at most 256 rows"))?;
    for (i, (dst, w)) in m.waypoints.iter_mut().zip(wps).enumerate() {
        floats_into(w, dst, &format!("Path.waypoints[{i}]"))?;
    }
    Ok(m)
}

fn pct_json(p: &Percentiles) -> Value {
    json!({ "p50": p.p50, "p90": p.p90, "p99": p.p99, "p999": p.p999, "max": p.max })
}

fn pct_from(v: &Value, key: &str, path: &str) -> Result<Percentiles> {
    let p = format!("{path}.{key}");
    let o = get(v, key, path)?;
    Ok(Percentiles {
        p50: u64_at(o, "p50", &p)?,
        p90: u64_at(o, "p90", &p)?,
        p99: u64_at(o, "p99", &p)?,
        p999: u64_at(o, "p999", &p)?,
        max: u64_at(o, "max", &p)?,
    })
}

/// `LoopStats` as JSON.
pub fn loop_stats_json(m: &LoopStats) -> Value {
    json!({
        "header": header_json(&m.header),
        "window_ticks": m.window_ticks,
        "total_ticks": m.total_ticks,
        "window_missed": m.window_missed,
        "total_missed": m.total_missed,
        "total_overruns": m.total_overruns,
        "nominal_period_ns": m.nominal_period_ns,
        "period_ns": pct_json(&m.period_ns),
        "lateness_ns": pct_json(&m.lateness_ns),
        "compute_ns": pct_json(&m.compute_ns),
        "rt_flags": m.rt_flags,
        "reserved": m.reserved,
    })
}

/// `LoopStats` from its JSON.
pub fn loop_stats_from(v: &Value) -> Result<LoopStats> {
    let p = "LoopStats";
    let mut m: LoopStats = shm_types::zeroed();
    m.header = header_from(v, p)?;
    m.window_ticks = u64_at(v, "window_ticks", p)?;
    m.total_ticks = u64_at(v, "total_ticks", p)?;
    m.window_missed = u64_at(v, "window_missed", p)?;
    m.total_missed = u64_at(v, "total_missed", p)?;
    m.total_overruns = u64_at(v, "total_overruns", p)?;
    m.nominal_period_ns = u64_at(v, "nominal_period_ns", p)?;
    m.period_ns = pct_from(v, "period_ns", p)?;
    m.lateness_ns = pct_from(v, "lateness_ns", p)?;
    m.compute_ns = pct_from(v, "compute_ns", p)?;
    m.rt_flags = u32_at(v, "rt_flags", p)?;
    m.reserved = u32_at(v, "reserved", p)?;
    Ok(m)
}

// ---------------------------------------------------------------------------------------
// JSON Schemas (draft 2020-12), one per channel, matching the encoding above.
// ---------------------------------------------------------------------------------------

fn s_uint(desc: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": desc })
}

fn s_float(desc: &str) -> Value {
    json!({ "type": ["number", "string"], "description": format!("{desc} (non-finite values are the strings NaN, Infinity, -Infinity)") })
}

fn s_id(desc: &str) -> Value {
    json!({ "type": "string", "pattern": "^0x[0-9a-f]{16}$", "description": desc })
}

fn s_floats(n: usize, desc: &str) -> Value {
    json!({ "type": "array", "items": { "type": ["number", "string"] }, "minItems": n, "maxItems": n, "description": desc })
}

fn s_text(n: usize, desc: &str) -> Value {
    json!({ "type": ["string", "array"], "maxLength": n, "items": { "type": "integer", "minimum": 0, "maximum": 255 }, "description": format!("{desc} (an array of the {n} raw bytes when not valid text)") })
}

fn s_object(title: Option<&str>, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let mut o = Map::new();
    for (k, v) in props {
        o.insert(k.to_owned(), v);
    }
    let mut s = json!({ "type": "object", "properties": o, "required": required, "additionalProperties": false });
    if let Some(t) = title {
        s["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        s["title"] = json!(t);
    }
    s
}

fn s_header() -> Value {
    s_object(
        None,
        vec![
            ("run_id", s_id("the sender's start-up nonce")),
            ("seq", s_uint("per-sender sequence number")),
            ("stamp_ns", s_uint("CLOCK_MONOTONIC when sent, ns")),
        ],
    )
}

fn s_pct(desc: &str) -> Value {
    let mut s = s_object(
        None,
        ["p50", "p90", "p99", "p999", "max"]
            .into_iter()
            .map(|k| (k, s_uint("ns")))
            .collect(),
    );
    s["description"] = json!(desc);
    s
}

/// The JSON Schema of the `ArmState` channel.
pub fn arm_state_schema() -> Value {
    let mut arm: Vec<(&str, Value)> = ARM_VECTORS
        .iter()
        .map(|n| (*n, s_floats(5, "[t1, t2, t3, d, jaw] (rad, m)")))
        .collect();
    arm.push((
        "operating_state",
        s_uint("1 disabled, 2 enabled, 3 busy, 4 holding, 5 fault, 6 e-stopped"),
    ));
    arm.push(("reserved", s_uint("padding, zero")));
    let arms = json!({ "type": "array", "minItems": 2, "maxItems": 2, "items": s_object(None, arm), "description": "needle_arm, gripper_arm" });
    s_object(
        Some("davinci.ArmState.v1"),
        vec![
            ("header", s_header()),
            ("tick", s_uint("controller tick index")),
            ("t_nominal_ns", s_uint("the tick's nominal time, ns")),
            ("path_id", s_uint("active path, 0 if none")),
            ("request_id", s_uint("request of the active path")),
            ("path_time_s", s_float("time into the path, s")),
            ("path_remaining_s", s_float("time left in the path, s")),
            ("step", s_uint("active step")),
            (
                "needle_holder",
                s_uint("1 needle arm, 2 gripper arm, 3 both, 4 free"),
            ),
            ("arms", arms),
        ],
    )
}

/// The JSON Schema of the `Event` channel.
pub fn event_schema() -> Value {
    s_object(
        Some("davinci.Event.v1"),
        vec![
            ("header", s_header()),
            ("path_id", s_uint("path concerned")),
            ("request_id", s_uint("request concerned")),
            ("tick", s_uint("controller tick")),
            ("t_ns", s_uint("CLOCK_MONOTONIC when it happened, ns")),
            ("value", s_float("value that goes with the reason")),
            ("limit", s_float("the limit it broke")),
            ("kind", s_uint("shm_types::EventKind tag")),
            ("step", s_uint("step concerned")),
            ("arm", s_uint("arm tag, 4294967295 for none")),
            ("reason", s_uint("reason code")),
            ("detail", s_text(96, "human-readable detail")),
        ],
    )
}

/// The JSON Schema of the `Path` channel.
pub fn path_schema() -> Value {
    let step = s_object(
        None,
        vec![
            ("kind", s_uint("1 move, 2 jaw")),
            ("arm_mask", s_uint("moving arms, bit i = arm tag i")),
            ("first", s_uint("first waypoint")),
            ("count", s_uint("number of waypoints")),
            ("jaw_arm", s_uint("jaw step: arm tag")),
            ("contacts", s_uint("allowed contact bits")),
            ("jaw_target", s_float("jaw step: target opening, rad")),
            ("dwell_s", s_float("jaw step: dwell, s")),
        ],
    );
    s_object(
        Some("davinci.Path.v2"),
        vec![
            ("header", s_header()),
            ("path_id", s_uint("path id")),
            ("request_id", s_uint("request answered")),
            (
                "controller_run_id",
                s_id("the controller run it was planned for"),
            ),
            ("planned_from_tick", s_uint("tick planned from")),
            ("robot_hash", s_id("robot description hash")),
            ("scenario", s_text(32, "scenario planned in")),
            ("n_steps", s_uint("steps in use")),
            ("n_waypoints", s_uint("waypoints in use")),
            (
                "steps",
                json!({ "type": "array", "maxItems": MAX_STEPS, "items": step }),
            ),
            (
                "waypoints",
                json!({ "type": "array", "maxItems": MAX_WAYPOINTS, "items": s_floats(10, "composite joint vector; entries past the step's arms are unused"), "description": "rows past the last one in use are all zero and omitted" }),
            ),
        ],
    )
}

/// The JSON Schema of the `LoopStats` channel.
pub fn loop_stats_schema() -> Value {
    s_object(
        Some("davinci.LoopStats.v1"),
        vec![
            ("header", s_header()),
            ("window_ticks", s_uint("ticks in this window")),
            ("total_ticks", s_uint("ticks since start")),
            ("window_missed", s_uint("missed ticks in this window")),
            ("total_missed", s_uint("missed ticks since start")),
            ("total_overruns", s_uint("compute longer than the period")),
            ("nominal_period_ns", s_uint("ns")),
            ("period_ns", s_pct("measured period")),
            ("lateness_ns", s_pct("wakeup lateness")),
            ("compute_ns", s_pct("compute time per tick")),
            ("rt_flags", s_uint("1 SCHED_FIFO, 2 mlockall, 4 pinned")),
            ("reserved", s_uint("padding, zero")),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::PathBuilder;

    /// The keys of every object in `v` match the schema's `properties` and `required`
    /// recursively, and every array length is within the schema's bounds.
    fn conforms(v: &Value, s: &Value, at: &str) {
        match v {
            Value::Object(o) => {
                let props = s["properties"].as_object().unwrap();
                let mut keys: Vec<&String> = o.keys().collect();
                let mut want: Vec<&String> = props.keys().collect();
                keys.sort();
                want.sort();
                assert_eq!(keys, want, "{at}");
                for (k, x) in o {
                    conforms(x, &props[k], &format!("{at}.{k}"));
                }
            }
            Value::Array(a) => {
                let types = s["type"].to_string();
                assert!(types.contains("array"), "{at}: {types}");
                if let Some(max) = s["maxItems"].as_u64() {
                    assert!(a.len() as u64 <= max, "{at}");
                }
                if let Some(items) = s.get("items") {
                    for (i, x) in a.iter().enumerate() {
                        conforms(x, items, &format!("{at}[{i}]"));
                    }
                }
            }
            Value::Number(n) => {
                let t = s["type"].to_string();
                if n.is_f64() {
                    assert!(t.contains("number"), "{at}: {t}");
                } else {
                    assert!(t.contains("integer") || t.contains("number"), "{at}: {t}");
                }
            }
            Value::String(_) => assert!(s["type"].to_string().contains("string"), "{at}"),
            other => panic!("{at}: unexpected {other}"),
        }
    }

    fn sample_state() -> ArmState {
        let mut m: ArmState = shm_types::zeroed();
        m.header = Header {
            run_id: 0xfedc_ba98_7654_3210,
            seq: 41,
            stamp_ns: 123_456_789_012,
        };
        m.tick = 41;
        m.path_time_s = 0.1 + 0.2;
        m.path_remaining_s = -0.0;
        m.needle_holder = 1;
        m.arms[1].setpoint_p = [0.617, -0.35, -0.0225, -0.15, 1e-300];
        m.arms[0].measured_v[2] = f64::from_bits(0x7ff8_0000_0000_0001);
        m.arms[0].measured_a[3] = f64::NEG_INFINITY;
        m.arms[1].reserved = 7;
        m
    }

    #[test]
    fn arm_state_round_trips_bit_exactly_and_fits_its_schema() {
        let m = sample_state();
        let v = arm_state_json(&m);
        conforms(&v, &arm_state_schema(), "ArmState");
        let text = serde_json::to_string(&v).unwrap();
        let back = arm_state_from(&serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(serde_json::to_string(&arm_state_json(&back)).unwrap(), text);
        assert_eq!(back.header, m.header);
        assert_eq!(back.path_remaining_s.to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            back.arms[0].measured_v[2].to_bits(),
            m.arms[0].measured_v[2].to_bits()
        );
        for a in 0..2 {
            for (x, y) in arm_vectors(&back.arms[a])
                .iter()
                .zip(arm_vectors(&m.arms[a]))
            {
                for j in 0..5 {
                    assert_eq!(x[j].to_bits(), y[j].to_bits());
                }
            }
        }
        assert_eq!(back.arms[1].reserved, 7);
        assert!(text.contains("\"run_id\":\"0xfedcba9876543210\""), "{text}");
    }

    #[test]
    fn path_event_and_stats_round_trip_and_fit_their_schemas() {
        let mut b = PathBuilder::new(5, 9, "free_handoff").for_controller(77, 1000, u64::MAX);
        let w: [[f64; 5]; 3] = [[0.0; 5], [0.1, 0.2, 0.3, 0.01, 0.5], [0.2; 5]];
        b.moves(shm_types::ArmMask::GRIPPER, w.iter().map(|r| &r[..]), 0)
            .unwrap();
        b.jaw(shm_types::ArmId::Gripper, 0.1, 0.25, 1).unwrap();
        let p = b.build();
        let v = path_json(&p);
        conforms(&v, &path_schema(), "Path");
        assert_eq!(v["waypoints"].as_array().unwrap().len(), 3);
        let back = path_from(&v).unwrap();
        assert_eq!(path_json(&back), v);
        assert_eq!(back.waypoints, p.waypoints);
        assert_eq!(back.steps, p.steps);

        let mut e: Event = shm_types::zeroed();
        e.kind = 5;
        e.value = f64::NAN;
        e.limit = f64::INFINITY;
        e.arm = shm_types::NO_ARM;
        e.detail = Text::from_str_truncated("jaw closed on the needle");
        let v = event_json(&e);
        conforms(&v, &event_schema(), "Event");
        let back = event_from(&v).unwrap();
        assert!(back.value.is_nan() && back.limit == f64::INFINITY);
        assert_eq!(back.detail, e.detail);
        // Invalid text survives as raw bytes.
        e.detail.bytes[90] = 0xff;
        let back = event_from(&event_json(&e)).unwrap();
        assert_eq!(back.detail.bytes, e.detail.bytes);

        let mut s: LoopStats = shm_types::zeroed();
        s.nominal_period_ns = 1_000_000;
        s.compute_ns.max = 34_335;
        let v = loop_stats_json(&s);
        conforms(&v, &loop_stats_schema(), "LoopStats");
        assert_eq!(loop_stats_json(&loop_stats_from(&v).unwrap()), v);
    }

    #[test]
    fn decoding_names_the_bad_field() {
        let mut v = arm_state_json(&sample_state());
        v["arms"][1]["setpoint_p"][2] = json!(true);
        let e = arm_state_from(&v).unwrap_err().to_string();
        assert!(e.contains("ArmState.arms[1].setpoint_p[2]"), "{e}");
    }
}
