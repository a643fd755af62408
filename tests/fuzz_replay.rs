//! The fuzz targets' checks on stable, in every test run: each corpus file of `fuzz/corpus/`
//! and seeded mutations of it (byte flips, truncations, splices). Coverage-guided fuzzing
//! of the same checks: see `fuzz/README.md`.

#[path = "fuzz_bodies.rs"]
mod bodies;

use std::path::Path;

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus").join(target);
    let mut files: Vec<Vec<u8>> =
        std::fs::read_dir(&dir).unwrap().map(|e| std::fs::read(e.unwrap().path()).unwrap()).collect();
    assert!(files.len() >= 3, "{}: corpus missing", dir.display());
    files.sort();
    files
}

/// `n` deterministic mutations of the corpus.
fn mutations(seeds: &[Vec<u8>], n: usize) -> impl Iterator<Item = Vec<u8>> + '_ {
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    (0..n).map(move |i| {
        let mut v = seeds[i % seeds.len()].clone();
        for _ in 0..1 + next() % 4 {
            let r = next();
            match r % 4 {
                0 if !v.is_empty() => {
                    let at = (r >> 8) as usize % v.len();
                    v[at] ^= 1 << ((r >> 40) % 8);
                }
                1 if !v.is_empty() => v.truncate((r >> 8) as usize % v.len()),
                2 => {
                    let other = &seeds[(r >> 8) as usize % seeds.len()];
                    let at = if v.is_empty() { 0 } else { (r >> 20) as usize % v.len() };
                    let from = if other.is_empty() { 0 } else { (r >> 32) as usize % other.len() };
                    v.splice(at..at, other[from..].iter().copied().take(16));
                }
                _ => v.push((r >> 8) as u8),
            }
        }
        v
    })
}

#[test]
fn config_parser_never_panics_and_round_trips() {
    let seeds = corpus("config");
    for input in seeds.iter().cloned().chain(mutations(&seeds, 5_000)) {
        bodies::config_text(&input);
    }
}

#[test]
fn impulse_validation_never_panics_and_stays_in_limits() {
    let seeds = corpus("impulse");
    for input in seeds.iter().cloned().chain(mutations(&seeds, 20_000)) {
        bodies::impulse_bytes(&input);
    }
}
