//! Bus-load bookkeeping: total busy time and the busiest fixed-length window.

/// Accumulates busy intervals (in nanoseconds, monotonically increasing) and tracks the peak
/// load over fixed windows `[k*w, (k+1)*w)`.
#[derive(Debug, Clone)]
pub(crate) struct LoadMeter {
    window_ns: u64,
    busy_total_ns: u64,
    window_index: u64,
    window_busy_ns: u64,
    peak: f64,
}

impl LoadMeter {
    pub fn new(window_ns: u64) -> Self {
        LoadMeter { window_ns: window_ns.max(1), busy_total_ns: 0, window_index: 0, window_busy_ns: 0, peak: 0.0 }
    }

    /// Records that the bus was busy from `start` to `end`, splitting across windows.
    pub fn add_busy(&mut self, mut start: u64, end: u64) {
        while start < end {
            let w = start / self.window_ns;
            self.enter_window(w);
            let window_end = (w + 1).saturating_mul(self.window_ns);
            let chunk_end = end.min(window_end);
            self.window_busy_ns += chunk_end - start;
            self.busy_total_ns += chunk_end - start;
            start = chunk_end;
        }
    }

    /// Moves the current window forward to the one containing `now`.
    pub fn advance_to(&mut self, now: u64) {
        self.enter_window(now / self.window_ns);
    }

    fn enter_window(&mut self, w: u64) {
        if w > self.window_index {
            self.peak = self.peak.max(self.current_load());
            self.window_index = w;
            self.window_busy_ns = 0;
        }
    }

    fn current_load(&self) -> f64 {
        self.window_busy_ns as f64 / self.window_ns as f64
    }

    /// Total busy time.
    pub fn busy_ns(&self) -> u64 {
        self.busy_total_ns
    }

    /// Highest load of any window so far, the current (partial) one included as a lower bound.
    pub fn peak(&self) -> f64 {
        self.peak.max(self.current_load())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn busy_time_splits_across_windows_and_peak_is_kept() {
        let mut m = LoadMeter::new(1000);
        m.add_busy(900, 1300); // 100 in window 0, 300 in window 1
        assert_eq!(m.busy_ns(), 400);
        m.add_busy(1300, 1800); // window 1 now 800 busy
        m.advance_to(5000);
        assert!((m.peak() - 0.8).abs() < 1e-12);
        m.add_busy(5000, 5100);
        assert!((m.peak() - 0.8).abs() < 1e-12);
        assert_eq!(m.busy_ns(), 1000);
    }
}
