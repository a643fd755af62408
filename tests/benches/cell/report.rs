//! The report: every table is printed as soon as it is measured and kept for the markdown
//! file, which is written once at the end (to a temporary file, then renamed, so a failed
//! run never leaves a half-written one).

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

use motion::timing::Percentiles;

#[derive(Default)]
pub struct Report {
    text: String,
}

impl Report {
    /// Appends markdown text and prints it.
    pub fn say(&mut self, markdown: &str) {
        println!("{markdown}");
        self.text.push_str(markdown);
        self.text.push('\n');
    }

    pub fn section(&mut self, title: &str, intro: &str) {
        self.say(&format!("## {title}\n\n{intro}\n"));
    }

    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        let mut t = format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(header.len()));
        for row in rows {
            let _ = writeln!(t, "| {} |", row.join(" | "));
        }
        self.say(&t);
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let tmp = path.with_extension("md.partial");
        std::fs::write(&tmp, &self.text)?;
        std::fs::rename(&tmp, path)
    }
}

/// Percentiles of raw nanosecond samples (sorted in place; exact, no buckets).
pub fn percentiles(samples: &mut [u64]) -> Percentiles {
    samples.sort_unstable();
    let at = |q: f64| {
        let rank = ((q * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
        samples[rank - 1]
    };
    Percentiles { p50_ns: at(0.5), p99_ns: at(0.99), p999_ns: at(0.999), max_ns: at(1.0) }
}

/// Microseconds, one decimal below 100 µs.
pub fn us(ns: u64) -> String {
    let us = ns as f64 / 1e3;
    if us < 100.0 {
        format!("{us:.1}")
    } else {
        format!("{us:.0}")
    }
}

/// "p50 / p99 / p99.9 / max" in µs.
pub fn quartet(p: &Percentiles) -> String {
    format!("{} / {} / {} / {}", us(p.p50_ns), us(p.p99_ns), us(p.p999_ns), us(p.max_ns))
}

/// Ratio of each percentile, "a / b".
pub fn ratios(a: &Percentiles, b: &Percentiles) -> String {
    let r = |x: u64, y: u64| format!("{:.2}", x as f64 / y.max(1) as f64);
    format!(
        "{} / {} / {} / {}",
        r(a.p50_ns, b.p50_ns),
        r(a.p99_ns, b.p99_ns),
        r(a.p999_ns, b.p999_ns),
        r(a.max_ns, b.max_ns)
    )
}

/// Standard output of a command, trimmed ("?" if it cannot run).
pub fn command_output(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "?".into())
}

pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "?".into())
}
