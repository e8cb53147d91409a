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
    /// How many entries of `table` are not finite, kept by [`TabularQ::update`] (the only
    /// writer): a check after every episode then costs nothing, where a scan of a 7-input table
    /// of 7 cells each (5.8 M entries) took nine tenths of a tabular run.
    nonfinite: usize,
}

impl TabularQ {
    /// A table of zeros (the paper initialises its network at random; a table starts neutral).
    pub fn new(ranges: Vec<(f64, f64)>, actions: usize, cfg: &TabularConfig) -> Self {
        let cells = cfg.bins.pow(ranges.len() as u32);
        TabularQ { table: vec![0.0; cells * actions], ranges, actions, cfg: cfg.clone(), nonfinite: 0 }
    }

    /// Whether every entry of the table is finite.
    pub fn is_finite(&self) -> bool {
        self.nonfinite == 0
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
        let was = self.table[k].is_finite();
        self.table[k] += self.cfg.learning_rate * error;
        match (was, self.table[k].is_finite()) {
            (true, false) => self.nonfinite += 1,
            (false, true) => self.nonfinite -= 1,
            _ => {}
        }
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

    /// The kept count answers as a scan of the table would, update by update, through entries
    /// that turn infinite and NaN (none comes back: ±∞ + α·(t ∓ ∞) is NaN).
    #[test]
    fn finiteness_is_the_tables_through_every_update() {
        let scan = |t: &TabularQ| t.table.iter().all(|x| x.is_finite());
        let states = [[0.1, -0.9], [0.6, 0.2], [0.9, 0.9]];
        let rewards = [1.0, -2.0, 0.5, f64::INFINITY, 3.0, f64::NEG_INFINITY, f64::NAN, f64::MAX];
        let mut t = q();
        let mut seen = [false; 2];
        for (i, &reward) in rewards.iter().cycle().take(60).enumerate() {
            let (state, next_state) = (&states[i % 3], &states[(i + 1) % 3]);
            let terminated = i % 4 == 0;
            t.update(&Transition { state, action: i % 3, reward, next_state, terminated });
            assert_eq!(t.is_finite(), scan(&t), "after update {i}");
            seen[usize::from(t.is_finite())] = true;
        }
        assert_eq!(seen, [true, true], "the updates never left the table finite, or never not");
    }
}
