//! Progress of a long run on stderr: a bar with simulations per second and ETA on a terminal, a
//! log line every 10 s otherwise, nothing when quiet.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Reports progress on a terminal with a bar, otherwise with a log line every 10 s.
pub struct Progress {
    bar: Option<ProgressBar>,
    log: Option<Mutex<(Instant, u64)>>,
    total: u64,
    per_sample: u64,
    start: Instant,
}

impl Progress {
    pub fn new(total_samples: u64, per_sample: u64, quiet: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        let bar = (!quiet && tty).then(|| {
            let bar = ProgressBar::with_draw_target(Some(total_samples), ProgressDrawTarget::stderr_with_hz(4));
            let per = per_sample as f64;
            bar.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} samples, {sims} sims/s, ETA {eta}",
                )
                .expect("valid template")
                .with_key(
                    "sims",
                    move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0}", s.per_sec() * per);
                    },
                )
                .progress_chars("=> "),
            );
            bar
        });
        let log = (!quiet && !tty).then(|| Mutex::new((Instant::now(), 0)));
        Self {
            bar,
            log,
            total: total_samples,
            per_sample,
            start: Instant::now(),
        }
    }

    pub fn inc(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
        if let Some(log) = &self.log {
            let mut g = log.lock().expect("progress lock");
            g.1 += 1;
            if g.0.elapsed() >= Duration::from_secs(10) || g.1 == self.total {
                let elapsed = self.start.elapsed().as_secs_f64();
                let rate = g.1 as f64 / elapsed.max(1e-9);
                let eta = (self.total - g.1) as f64 / rate.max(1e-9);
                eprintln!(
                    "quadmc: {}/{} samples, {:.0} simulations/s, ETA {:.0} s",
                    g.1,
                    self.total,
                    rate * self.per_sample as f64,
                    eta
                );
                g.0 = Instant::now();
            }
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
