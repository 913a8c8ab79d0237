//! Import streams (issue 12, item 5): a recording of any length is read and inspected in
//! bounded memory. A generated CSV of 600,000 rows (about 1.7 hours at 100 Hz; 53 MB of
//! samples if they were collected) goes through `CsvSamples` and `Inspector` while the
//! process's peak RSS grows by less than 24 MB.

use std::io::Read;

use plasys_core::recording::{CsvSamples, ImportOptions, Inspector};

/// A CSV produced on the fly: a still second, then a periodic "walk", at 100 Hz.
struct Generated {
    row: usize,
    rows: usize,
    pending: Vec<u8>,
    pos: usize,
}

impl Read for Generated {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.pos == self.pending.len() {
            self.pending.clear();
            self.pos = 0;
            if self.row == 0 {
                self.pending.extend_from_slice(b"t_s,ax,ay,az,gx,gy,gz\n");
            }
            while self.pending.len() < 8192 && self.row < self.rows {
                let i = self.row;
                let t = i as f64 * 0.01;
                let line = if i < 200 {
                    format!("{t:.2},0,0.1,9.8,0.001,0,0.002\n")
                } else {
                    let ph = (t * 6.0).sin();
                    format!(
                        "{t:.2},{:.4},0,{:.4},0,{:.4},0\n",
                        5.0 * ph,
                        9.8 + 15.0 * ph,
                        6.0 * ph
                    )
                };
                self.pending.extend_from_slice(line.as_bytes());
                self.row += 1;
            }
        }
        let n = buf.len().min(self.pending.len() - self.pos);
        buf[..n].copy_from_slice(&self.pending[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

/// Peak resident set size of this process, kB (Linux).
fn vm_hwm_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_long_recording_is_inspected_in_bounded_memory() {
    let rows = 600_000;
    let before = vm_hwm_kb();
    let src = Generated {
        row: 0,
        rows,
        pending: Vec::new(),
        pos: 0,
    };
    let mut csv = CsvSamples::new(src, "generated.csv", &ImportOptions::default()).expect("header");
    let mut ins = Inspector::new();
    while let Some(s) = csv.next_sample().expect("row") {
        ins.push(&s);
    }
    let report = ins.finish(0, 0, 0);
    assert_eq!(report.samples, rows);
    assert!((report.rate_hz - 100.0).abs() < 1e-3, "{}", report.rate_hz);
    assert!((report.duration_s - (rows - 1) as f64 * 0.01).abs() < 1e-6);
    assert_eq!(report.gap_count, 0);
    assert!(report.still_period_count >= 1);
    match (before, vm_hwm_kb()) {
        (Some(b), Some(a)) => {
            let grown_kb = a.saturating_sub(b);
            assert!(
                grown_kb < 24 * 1024,
                "peak RSS grew by {grown_kb} kB reading {rows} rows"
            );
        }
        _ => eprintln!("skipping the memory check: /proc/self/status not readable"),
    }
}
