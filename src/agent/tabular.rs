//! A tabular Q-learner on a discretised state: each input of the observation is cut into equal
//! cells over its range, and Q is a table over (cell tuple, action), updated by eq. 4 as written.

use super::nnq::{td_target, Transition};

/// The tabular learner's knobs.
#[derive(Clone, Debug, PartialEq)]
pub struct TabularConfig {
    /// Cells per input dimension (each normalised input's range cut into equal cells), ≥ 2.
    pub bins: usize,
    /// α of eq. 4.
    pub learning_rate: f64,
    /// γ of eq. 5, in (0, 1).
    pub gamma: f64,
}

/// Q as a table; `ranges[d]` is the range of observation input `d`.
#[derive(Clone, Debug)]
pub struct TabularQ {
    ranges: Vec<(f64, f64)>,
    actions: usize,
    cfg: TabularConfig,
    table: Vec<f64>,
}

impl TabularQ {
    /// A table of zeros (the paper initialises its network at random; a table starts neutral).
    pub fn new(ranges: Vec<(f64, f64)>, actions: usize, cfg: &TabularConfig) -> Self {
        let cells = cfg.bins.pow(ranges.len() as u32);
        TabularQ { table: vec![0.0; cells * actions], ranges, actions, cfg: cfg.clone() }
    }

    /// Whether every entry of the table is finite.
    pub fn is_finite(&self) -> bool {
        self.table.iter().all(|x| x.is_finite())
    }

    /// The number of discrete states.
    pub fn states(&self) -> usize {
        self.table.len() / self.actions
    }

    /// The discrete state of an observation: the cell of each input, mixed radix.
    pub fn index(&self, s: &[f64]) -> usize {
        let b = self.cfg.bins;
        s.iter().zip(&self.ranges).fold(0, |acc, (&v, &(lo, hi))| {
            let f = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
            let cell = ((f * b as f64) as usize).min(b - 1);
            acc * b + cell
        })
    }

    /// Q(s, ·) for every action.
    pub fn q_values(&self, s: &[f64]) -> &[f64] {
        let i = self.index(s) * self.actions;
        &self.table[i..i + self.actions]
    }

    /// eq. 4 on the table: Q(s_t, a_t) ← Q(s_t, a_t) + α·(target − Q(s_t, a_t)), toward eq. 5's
    /// target r + γ·max_b Q(s_{t+1}, b) ([`td_target`]), with no bootstrap from a terminal state.
    /// Returns the TD error before the update.
    pub fn update(&mut self, t: &Transition) -> f64 {
        // eq. 5.
        let target = td_target(t.reward, self.cfg.gamma, t.terminated, || {
            self.q_values(t.next_state).iter().copied().fold(f64::NEG_INFINITY, f64::max)
        });
        // eq. 4.
        let k = self.index(t.state) * self.actions + t.action;
        let error = target - self.table[k];
        self.table[k] += self.cfg.learning_rate * error;
        error
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q() -> TabularQ {
        TabularQ::new(
            vec![(0.0, 1.0), (-1.0, 1.0)],
            3,
            &TabularConfig { bins: 4, learning_rate: 0.5, gamma: 0.9 },
        )
    }

    #[test]
    fn cells_are_mixed_radix_and_clamped() {
        let t = q();
        assert_eq!(t.states(), 16);
        // (0.3 → cell 1 of [0, 1]; 0.6 → (0.6 + 1)/2 = 0.8 → cell 3 of [−1, 1]): 1·4 + 3 = 7.
        assert_eq!(t.index(&[0.3, 0.6]), 7);
        // The upper edge and beyond fall in the last cell; below the range in the first.
        assert_eq!(t.index(&[1.0, 1.0]), 15);
        assert_eq!(t.index(&[-5.0, -2.0]), 0);
    }

    #[test]
    fn eq4_hand_computed() {
        let mut t = q();
        let s = [0.3, 0.6];
        let s2 = [0.9, 0.0];
        // Terminal: target = r = 1; Q ← 0 + 0.5·(1 − 0) = 0.5.
        let e =
            t.update(&Transition { state: &s, action: 2, reward: 1.0, next_state: &s2, terminated: true });
        assert_eq!(e, 1.0);
        assert_eq!(t.q_values(&s), &[0.0, 0.0, 0.5]);
        // Bootstrapped from s (max 0.5): target = −0.3 + 0.9·0.5 = 0.15 for (s2, 0).
        t.update(&Transition { state: &s2, action: 0, reward: -0.3, next_state: &s, terminated: false });
        assert!((t.q_values(&s2)[0] - 0.075).abs() < 1e-12);
    }
}
