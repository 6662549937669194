//! Mangled versions of a valid input file, for the hostile-input property tests of every crate
//! (each includes this file with `#[path]`, since test crates of different packages share no
//! module): truncations, bit flips, numbers swapped for NaN, overflowing or negative values, and
//! dropped lines (a pretty-printed JSON file or a URDF holds one key or element per line, so a
//! dropped line is a dropped key).

// Each including crate uses a subset.
#![allow(dead_code)]

use proptest::prelude::*;
use proptest::sample::Index;

/// What a number in a text file is swapped for: values that parse as numbers in some readers
/// and not others (NaN, 1e400 overflowing to infinity, -0), integers just past `u32`, `u64` and
/// `i64`, negatives where counts are expected, and values of the wrong JSON type.
pub const HOSTILE_NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "-1",
    "0",
    "1e38",
    "3.5e38",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775809",
    "99999999999999999999999999999",
    "0.5",
    "\"7\"",
    "null",
    "true",
    "[]",
    "{}",
];

/// One edit of a file.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Cut the file at a byte.
    Truncate(Index),
    /// Flip one bit of one byte.
    Flip(Index, u8),
    /// Replace the n-th number with one of [`HOSTILE_NUMBERS`].
    Number(Index, Index),
    /// Delete one line.
    DropLine(Index),
    /// Duplicate one line (a repeated key or element).
    DupLine(Index),
}

/// One to four edits.
pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        1 => any::<Index>().prop_map(Edit::Truncate),
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        4 => (any::<Index>(), any::<Index>()).prop_map(|(i, r)| Edit::Number(i, r)),
        2 => any::<Index>().prop_map(Edit::DropLine),
        1 => any::<Index>().prop_map(Edit::DupLine),
    ];
    prop::collection::vec(edit, 1..=4)
}

/// Byte ranges of the numbers in `text`: maximal runs of digits, `.`, `e`, `E`, `+`, `-` that
/// start with a digit or a `-` followed by a digit.
pub fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit() || (text[i] == b'-' && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        // A digit inside a word (`link_7`, `iiwa14`) is a name, not a number.
        let in_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if starts && !in_word {
            let start = i;
            i += 1;
            while i < text.len() && (text[i].is_ascii_digit() || matches!(text[i], b'.' | b'e' | b'E' | b'+' | b'-')) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

fn line_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &c) in text.iter().enumerate() {
        if c == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        spans.push((start, text.len()));
    }
    spans
}

/// `input` with `edits` applied in order.
pub fn apply(input: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut t = input.to_vec();
    for e in edits {
        if t.is_empty() {
            break;
        }
        match e {
            Edit::Truncate(i) => t.truncate(i.index(t.len())),
            Edit::Flip(i, bit) => {
                let at = i.index(t.len());
                t[at] ^= 1 << bit;
            }
            Edit::Number(i, r) => {
                let spans = number_spans(&t);
                if spans.is_empty() {
                    continue;
                }
                let (a, b) = spans[i.index(spans.len())];
                let with = HOSTILE_NUMBERS[r.index(HOSTILE_NUMBERS.len())];
                t.splice(a..b, with.bytes());
            }
            Edit::DropLine(i) => {
                let lines = line_spans(&t);
                let (a, b) = lines[i.index(lines.len())];
                t.drain(a..b);
            }
            Edit::DupLine(i) => {
                let lines = line_spans(&t);
                let (a, b) = lines[i.index(lines.len())];
                let line = t[a..b].to_vec();
                t.splice(b..b, line);
            }
        }
    }
    t
}

/// Every number of `text` replaced, one at a time, by each hostile value: the exhaustive
/// counterpart of [`Edit::Number`] for short files.
pub fn each_number_swapped(text: &str) -> impl Iterator<Item = String> + '_ {
    let spans = number_spans(text.as_bytes());
    spans.into_iter().flat_map(move |(a, b)| HOSTILE_NUMBERS.iter().map(move |w| format!("{}{w}{}", &text[..a], &text[b..])))
}

/// A message is one line: no line break, not empty.
pub fn one_line(msg: &str) -> bool {
    !msg.trim().is_empty() && !msg.contains('\n') && !msg.contains('\r')
}

/// Every file and folder under `dir` with its bytes (folders empty): what "a failed command left
/// the folder unchanged" compares. Unreadable entries count as empty.
pub fn snapshot(dir: &std::path::Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p.clone());
                out.insert(p, Vec::new());
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap_or_default());
            }
        }
    }
    out
}
