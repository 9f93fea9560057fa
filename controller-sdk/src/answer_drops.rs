//! Deliberately lost answers: a wrapper around any [`Controller`] that computes every period's
//! commands but drops a seeded random fraction of them, as a loaded machine or a lossy link
//! would. The plant then counts the period as missing and its inverters keep the last
//! reference (an αβ vector stays where it was; a rotating phasor keeps rotating). Used by tests
//! and by the examples' `--drop-answers` option.

use crate::controller::{Controller, DriveCommands};
use crate::wire::{PlantInfo, PlantState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Why a drop setting was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("drop fraction {0} is invalid: expected a number in 0..1")]
pub struct DropFractionError(pub f64);

/// `inner`, with a fraction of its answers dropped at random.
#[derive(Debug, Clone)]
pub struct DropAnswers<C> {
    inner: C,
    fraction: f64,
    rng: ChaCha8Rng,
    dropped: u64,
}

impl<C: Controller> DropAnswers<C> {
    /// Drop each answer with probability `fraction` (0..1), from a random stream seeded with
    /// `seed` (the same seed drops the same periods: ChaCha8, identical on every platform).
    pub fn new(inner: C, fraction: f64, seed: u64) -> Result<Self, DropFractionError> {
        if !(0.0..=1.0).contains(&fraction) {
            return Err(DropFractionError(fraction));
        }
        Ok(Self {
            inner,
            fraction,
            rng: ChaCha8Rng::seed_from_u64(seed),
            dropped: 0,
        })
    }

    /// Answers dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The wrapped controller, mutable.
    pub fn inner_mut(&mut self) -> &mut C {
        &mut self.inner
    }
}

impl<C: Controller> Controller for DropAnswers<C> {
    fn init(&mut self, info: &PlantInfo) {
        self.inner.init(info);
    }

    fn step(&mut self, state: &PlantState) -> DriveCommands {
        self.inner.step(state)
    }

    /// The inner controller steps every period (its state stays in time); its answer is then
    /// dropped with the set probability.
    fn answer(&mut self, state: &PlantState) -> Option<DriveCommands> {
        let cmds = self.inner.answer(state);
        if self.rng.gen_bool(self.fraction) {
            self.dropped += 1;
            return None;
        }
        cmds
    }

    fn finished(&self, state: &PlantState) -> bool {
        self.inner.finished(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::DriveCommand;

    struct Constant;

    impl Controller for Constant {
        fn step(&mut self, _: &PlantState) -> DriveCommands {
            DriveCommands {
                slewing: DriveCommand::enabled(1.0, 0.0),
                derricking: DriveCommand::disabled(),
            }
        }
    }

    fn pattern(seed: u64) -> Vec<bool> {
        let mut c = DropAnswers::new(Constant, 0.3, seed).unwrap();
        (0..10_000)
            .map(|_| c.answer(&PlantState::default()).is_none())
            .collect()
    }

    #[test]
    fn drops_the_set_fraction_reproducibly() {
        let a = pattern(7);
        assert_eq!(a, pattern(7), "same seed, same drops");
        assert_ne!(a, pattern(8));
        let n = a.iter().filter(|&&d| d).count();
        // Binomial(10 000, 0.3): σ ≈ 46.
        assert!((2800..3200).contains(&n), "{n} drops");
    }

    #[test]
    fn refuses_fractions_outside_0_to_1() {
        assert!(DropAnswers::new(Constant, 1.5, 0).is_err());
        assert!(DropAnswers::new(Constant, f64::NAN, 0).is_err());
    }
}
