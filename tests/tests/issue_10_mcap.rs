//! Issue #10: `sim-bridge record` writes MCAP that an independent reader decodes.
//!
//! The reader here is written from the MCAP specification (records, chunks, schema and
//! channel records), not from our writer's code or the `mcap` crate: it walks the data
//! section, opens the uncompressed chunks, and reads `ArmState` fields back out of the JSON
//! messages, which are compared bit for bit with what a subscriber of the test received
//! from the controller directly.
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use shm_types::ArmState;
use tests::stack::{Daemon, bin, client, unique_instance, wait_for_heartbeat};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A little-endian cursor over one record body.
struct Cur<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: usize) -> &'a [u8] {
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        s
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take(2).try_into().unwrap())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        String::from_utf8(self.take(n).to_vec()).unwrap()
    }
    fn rest(&mut self) -> &'a [u8] {
        self.take(self.b.len() - self.at)
    }
}

#[derive(Debug, Default)]
struct Parsed {
    /// schema id -> (name, encoding, data)
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    /// channel id -> (topic, schema id, message encoding)
    channels: HashMap<u16, (String, u16, String)>,
    /// (channel id, sequence, log time, publish time, data)
    messages: Vec<(u16, u32, u64, u64, Vec<u8>)>,
    metadata: Vec<(String, Vec<(String, String)>)>,
    saw_data_end: bool,
}

/// Walks `records`, descending into chunks.
fn walk(records: &[u8], out: &mut Parsed) {
    let mut c = Cur { b: records, at: 0 };
    while c.at < records.len() {
        let op = c.take(1)[0];
        let len = c.u64() as usize;
        let body = c.take(len);
        let mut r = Cur { b: body, at: 0 };
        match op {
            0x03 => {
                let id = r.u16();
                let name = r.string();
                let enc = r.string();
                let n = r.u32() as usize;
                out.schemas.insert(id, (name, enc, r.take(n).to_vec()));
            }
            0x04 => {
                let id = r.u16();
                let schema = r.u16();
                let topic = r.string();
                let enc = r.string();
                out.channels.insert(id, (topic, schema, enc));
            }
            0x05 => {
                let ch = r.u16();
                let seq = r.u32();
                let log = r.u64();
                let publish = r.u64();
                out.messages
                    .push((ch, seq, log, publish, r.rest().to_vec()));
            }
            0x06 => {
                let _start = r.u64();
                let _end = r.u64();
                let size = r.u64() as usize;
                let _crc = r.u32();
                let compression = r.string();
                assert_eq!(
                    compression, "",
                    "this reader only knows uncompressed chunks"
                );
                let n = r.u64() as usize;
                let inner = r.take(n);
                assert_eq!(inner.len(), size);
                walk(inner, out);
            }
            0x0C => {
                let name = r.string();
                let map_len = r.u32() as usize;
                let mut m = Cur {
                    b: r.take(map_len),
                    at: 0,
                };
                let mut kv = Vec::new();
                while m.at < map_len {
                    kv.push((m.string(), m.string()));
                }
                out.metadata.push((name, kv));
            }
            0x0F => {
                out.saw_data_end = true;
                return;
            }
            _ => {}
        }
    }
}

fn parse(file: &[u8]) -> Parsed {
    assert_eq!(&file[..8], MAGIC, "leading magic");
    assert_eq!(
        &file[file.len() - 8..],
        MAGIC,
        "trailing magic: file not finalized"
    );
    let mut p = Parsed::default();
    walk(&file[8..file.len() - 8], &mut p);
    p
}

#[test]
fn a_recording_finalized_by_sigterm_reads_back_with_an_independent_parser() {
    let instance = unique_instance("i10mcap");
    let dir = std::env::temp_dir().join(format!("{instance}"));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("rec.mcap");
    let t = client(&instance, "i10-test").unwrap();
    let mut c = Daemon::spawn("controller", &instance, &[], None).unwrap();
    wait_for_heartbeat(&t, shm_types::Role::Controller, Duration::from_secs(10)).unwrap();
    let direct = t.subscriber::<ArmState>(64).unwrap();

    let rec = Command::new(bin("sim-bridge").unwrap())
        .args(["record", "--json", "--meta", "purpose=test", "--instance"])
        .arg(instance.as_str())
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "recorder did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // Our own copy of what the controller published while the recorder ran.
    let mut seen: HashMap<u64, ArmState> = HashMap::new();
    let t1 = Instant::now();
    while t1.elapsed() < Duration::from_millis(600) {
        while let Some(m) = direct.receive_copy().unwrap() {
            seen.insert(m.header.seq, m);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // SAFETY: kill with a pid we spawned and a valid signal.
    unsafe { libc::kill(rec.id() as i32, libc::SIGTERM) };
    let o = rec.wait_with_output().unwrap();
    assert!(o.status.success(), "recorder exit {}", o.status);
    let summary: Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();

    let p = parse(&std::fs::read(&out).unwrap());
    assert!(p.saw_data_end);
    let (&state_ch, (_, schema_id, enc)) = p
        .channels
        .iter()
        .find(|(_, (topic, _, _))| topic == "/controller/state")
        .expect("a /controller/state channel");
    assert_eq!(enc, "json");
    let (name, schema_enc, schema) = &p.schemas[schema_id];
    assert_eq!(
        (name.as_str(), schema_enc.as_str()),
        ("davinci.ArmState.v1", "jsonschema")
    );
    let schema: Value = serde_json::from_slice(schema).unwrap();
    assert_eq!(schema["type"], "object");
    assert!(schema["properties"]["arms"].is_object());
    let meta = p
        .metadata
        .iter()
        .find(|(n, _)| n == "davinci.recording")
        .unwrap();
    assert!(
        meta.1
            .contains(&("instance".into(), instance.as_str().into()))
    );
    assert!(meta.1.contains(&("purpose".into(), "test".into())));

    let states: Vec<_> = p.messages.iter().filter(|m| m.0 == state_ch).collect();
    assert_eq!(
        states.len() as u64,
        summary["messages"]["arm_state"].as_u64().unwrap(),
        "{summary}"
    );
    assert!(states.len() > 300, "only {} states in 0.6 s", states.len());
    let mut compared = 0;
    for (_, seq, log, publish, data) in &states {
        let v: Value = serde_json::from_slice(data).unwrap();
        let stamp = v["header"]["stamp_ns"].as_u64().unwrap();
        assert_eq!((*log, *publish), (stamp, stamp));
        let wire_seq = v["header"]["seq"].as_u64().unwrap();
        assert_eq!(*seq, wire_seq as u32);
        if let Some(m) = seen.get(&wire_seq) {
            assert_eq!(v["tick"].as_u64().unwrap(), m.tick);
            for arm in 0..2 {
                for j in 0..5 {
                    let got = v["arms"][arm]["setpoint_p"][j].as_f64().unwrap();
                    assert_eq!(got.to_bits(), m.arms[arm].setpoint_p[j].to_bits());
                    let got = v["arms"][arm]["measured_p"][j].as_f64().unwrap();
                    assert_eq!(got.to_bits(), m.arms[arm].measured_p[j].to_bits());
                }
            }
            compared += 1;
        }
    }
    assert!(compared > 300, "only {compared} states matched by seq");
    // The recorder's own reader agrees with the independent one.
    let ours = sim_bridge::recording::Recording::read(&out).unwrap();
    assert_eq!(ours.arm_states().count(), states.len());
    std::fs::remove_dir_all(&dir).unwrap();
}
