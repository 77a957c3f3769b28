//! Fuzzing on the stable toolchain (issue #9): the scene parser must never panic, whatever
//! it is given. Random mutations of the shipped default scene (byte flips, deletions,
//! insertions, duplicated and truncated spans, numbers swapped for extreme or non-finite
//! values) go through `SceneFile::from_toml_str`; every outcome must be `Ok` or a typed error.
//! (The wire validators have their own corpora in `shm-types/tests/corruption.rs`.)
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use sim_bridge::{DEFAULT_SCENE_TOML, SceneFile};

/// One mutation of the scene text.
#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    Insert { at: usize, text: String },
    Duplicate { at: usize, len: usize },
    Truncate { at: usize },
    Number { nth: usize, with: &'static str },
}

const NUMBERS: [&str; 10] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "-0.0",
    "1e-320",
    "99999999999999999999",
    "-1",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let n = DEFAULT_SCENE_TOML.len();
    prop_oneof![
        (0..n, any::<u8>()).prop_map(|(at, byte)| Mutation::Flip { at, byte }),
        (0..n, 1..200usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (
            0..n,
            prop::sample::select(vec![
                "[",
                "]",
                "=",
                "\"",
                "\n",
                "[[scenarios]]\n",
                "[[setups]]\n",
                "x = 1\n",
                "{",
                "'''",
                "\u{0}",
                "é",
                "#",
            ])
        )
            .prop_map(|(at, t)| Mutation::Insert {
                at,
                text: t.to_string()
            }),
        (0..n, 1..400usize).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (0..n).prop_map(|at| Mutation::Truncate { at }),
        (0..400usize, prop::sample::select(NUMBERS.to_vec()))
            .prop_map(|(nth, with)| Mutation::Number { nth, with }),
    ]
}

/// The largest char boundary at or below `i`.
fn floor(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(src: &str, m: &Mutation) -> String {
    let mut bytes = src.as_bytes().to_vec();
    match m {
        Mutation::Flip { at, byte } => {
            if bytes.is_empty() {
                return String::new();
            }
            let i = at % bytes.len();
            bytes[i] = *byte;
            // Invalid UTF-8 cannot reach a &str parser: keep what the lossy conversion makes.
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Mutation::Delete { at, len } => {
            let a = floor(src, *at);
            let b = floor(src, at + len);
            format!("{}{}", &src[..a], &src[b..])
        }
        Mutation::Insert { at, text } => {
            let a = floor(src, *at);
            format!("{}{text}{}", &src[..a], &src[a..])
        }
        Mutation::Duplicate { at, len } => {
            let a = floor(src, *at);
            let b = floor(src, at + len);
            format!("{}{}{}", &src[..b], &src[a..b], &src[b..])
        }
        Mutation::Truncate { at } => src[..floor(src, *at)].to_string(),
        Mutation::Number { nth, with } => {
            // Replace the nth numeric literal after an `=` or in an array.
            let mut count = 0;
            let mut out = String::with_capacity(src.len());
            let mut chars = src.char_indices().peekable();
            let mut prev = ' ';
            while let Some((_, c)) = chars.next() {
                let starts =
                    (c.is_ascii_digit() || c == '-') && matches!(prev, ' ' | '[' | ',' | '=');
                if starts {
                    let mut lit = String::from(c);
                    while let Some(&(_, d)) = chars.peek() {
                        if d.is_ascii_alphanumeric() || matches!(d, '.' | '-' | '+' | '_') {
                            lit.push(d);
                            chars.next();
                        } else {
                            break;
                        }
                    }
                    if count == *nth {
                        out.push_str(with);
                    } else {
                        out.push_str(&lit);
                    }
                    count += 1;
                    prev = 'x';
                    continue;
                }
                out.push(c);
                prev = c;
            }
            out
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_never_panic(ms in prop::collection::vec(mutation(), 1..4)) {
        let mut src = DEFAULT_SCENE_TOML.to_string();
        for m in &ms {
            src = apply(&src, m);
        }
        // Ok or a typed error; a panic fails the test. An accepted scene must be usable.
        if let Ok(scene) = SceneFile::from_toml_str(&src) {
            let _ = scene.default_setup();
        }
    }
}

#[test]
fn the_unmutated_scene_parses_and_the_mutators_change_it() {
    assert!(SceneFile::from_toml_str(DEFAULT_SCENE_TOML).is_ok());
    let m = Mutation::Number {
        nth: 3,
        with: "nan",
    };
    let out = apply(DEFAULT_SCENE_TOML, &m);
    assert_ne!(out, DEFAULT_SCENE_TOML);
    assert!(out.contains("nan"));
    // A non-finite number where the scene needs a finite one is refused, not accepted.
    let all_nan = (0..60).fold(DEFAULT_SCENE_TOML.to_string(), |s, i| {
        apply(
            &s,
            &Mutation::Number {
                nth: i,
                with: "nan",
            },
        )
    });
    assert!(SceneFile::from_toml_str(&all_nan).is_err());
}
