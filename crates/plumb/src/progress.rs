//! Progress reporting: the library talks to this trait; only the CLI knows indicatif.

/// Receives progress from long-running stages. All methods have no-op defaults.
pub trait Progress: Sync {
    /// A stage starts; `total` is the expected work units (points, iterations), when known.
    fn start(&self, _stage: &str, _total: Option<u64>) {}
    /// `done` more units of a stage were completed.
    fn advance(&self, _stage: &str, _done: u64) {}
    /// A stage ended.
    fn finish(&self, _stage: &str) {}
    /// A short human message (a warning or a figure worth seeing).
    fn note(&self, _msg: &str) {}
}

/// Progress that shows nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {}

/// Times the pipeline's stages and drives their progress: one place that starts a stage's
/// bar, times it and ends it, so that the pipeline reads as its list of stages.
///
/// A stage run more than once (one pass per candidate pose) adds to its first entry, so the
/// timings keep the pipeline's order with one line per stage.
pub struct StageClock<'a> {
    progress: &'a dyn Progress,
    timings: Vec<(&'static str, f64)>,
}

impl<'a> StageClock<'a> {
    /// A clock that reports to `progress`.
    pub fn new(progress: &'a dyn Progress) -> Self {
        StageClock {
            progress,
            timings: Vec::new(),
        }
    }

    /// The progress the stages report to.
    pub fn progress(&self) -> &'a dyn Progress {
        self.progress
    }

    /// Runs a stage with a progress bar of `total` units (when known).
    pub fn run<T>(&mut self, stage: &'static str, total: Option<u64>, f: impl FnOnce() -> T) -> T {
        self.progress.start(stage, total);
        let out = self.time(stage, f);
        self.progress.finish(stage);
        out
    }

    /// Runs a stage that shows no bar of its own (it is short, or reports inside `f`).
    pub fn time<T>(&mut self, stage: &'static str, f: impl FnOnce() -> T) -> T {
        let t = std::time::Instant::now();
        let out = f();
        self.record(stage, t.elapsed().as_secs_f64());
        out
    }

    /// Adds `secs` to a stage timed elsewhere (a branch that ran on another thread).
    pub fn record(&mut self, stage: &'static str, secs: f64) {
        match self.timings.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, t)) => *t += secs,
            None => self.timings.push((stage, secs)),
        }
    }

    /// Stage names and seconds, in the order the stages first ran.
    pub fn into_timings(self) -> Vec<(&'static str, f64)> {
        self.timings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);

    impl Progress for Log {
        fn start(&self, stage: &str, total: Option<u64>) {
            self.0
                .lock()
                .unwrap()
                .push(format!("start {stage} {total:?}"));
        }
        fn finish(&self, stage: &str) {
            self.0.lock().unwrap().push(format!("finish {stage}"));
        }
    }

    #[test]
    fn repeated_stages_add_up_in_first_run_order() {
        let log = Log::default();
        let mut clock = StageClock::new(&log);
        assert_eq!(clock.run("register", None, || 7), 7);
        for _ in 0..2 {
            clock.run("segment", Some(3), || ());
            clock.time("match", || ());
        }
        clock.record("register", 1.0);
        let t = clock.into_timings();
        let names: Vec<_> = t.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["register", "segment", "match"]);
        assert!(t[0].1 >= 1.0);
        let log = log.0.into_inner().unwrap();
        assert_eq!(
            log,
            [
                "start register None",
                "finish register",
                "start segment Some(3)",
                "finish segment",
                "start segment Some(3)",
                "finish segment"
            ]
        );
    }
}
