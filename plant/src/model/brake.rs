//! Timing of the holding brake: a spring-applied brake is released by its coil and closes
//! when the coil is switched off, each after a delay (the drive's brake control plus the
//! brake's mechanical response). The brake follows the inverter: it starts releasing when the
//! inverter runs and engaging when it stops (switched off or tripped).

/// The four states a controller sees (`wire::plant_to_controller::brake_state`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BrakeState {
    /// Closed: holds the shaft.
    #[default]
    Engaged,
    /// Inverter running, brake still closed until the release delay has passed.
    Releasing,
    /// Open.
    Released,
    /// Inverter stopped, brake still open until the engage delay has passed (the drive coasts).
    Engaging,
}

impl BrakeState {
    /// Whether the brake acts on the shaft.
    pub fn holds(self) -> bool {
        matches!(self, BrakeState::Engaged | BrakeState::Releasing)
    }
}

/// The brake's state machine, advanced once per plant step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeTimer {
    state: BrakeState,
    remaining: u64,
    engage_steps: u64,
    release_steps: u64,
}

impl BrakeTimer {
    /// An engaged brake with delays `engage_s`, `release_s` \[s\], counted in whole plant steps
    /// of `dt` \[s\].
    pub fn new(engage_s: f64, release_s: f64, dt: f64) -> Self {
        Self {
            state: BrakeState::Engaged,
            remaining: 0,
            engage_steps: (engage_s / dt).round() as u64,
            release_steps: (release_s / dt).round() as u64,
        }
    }

    /// State over the next step.
    pub fn state(&self) -> BrakeState {
        self.state
    }

    /// Before a step: follow the inverter (`running`), count the delay down.
    #[inline(always)]
    pub fn advance(&mut self, running: bool) {
        use BrakeState::*;
        self.state = match (self.state, running) {
            (Engaged, true) => {
                self.remaining = self.release_steps;
                Releasing
            }
            // Stopped before the brake opened: it never left the shaft.
            (Releasing, false) => Engaged,
            (Released, false) => {
                self.remaining = self.engage_steps;
                Engaging
            }
            // Running again before it closed: it stays open.
            (Engaging, true) => Released,
            (s, _) => s,
        };
        match self.state {
            Releasing | Engaging if self.remaining > 0 => self.remaining -= 1,
            Releasing => self.state = Released,
            Engaging => self.state = Engaged,
            Engaged | Released => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_releases_and_engages_after_its_delays() {
        let mut b = BrakeTimer::new(3e-3, 2e-3, 1e-3);
        let mut seen = Vec::new();
        for running in [true, true, true, true, false, false, false, false, false] {
            b.advance(running);
            seen.push(b.state());
        }
        use BrakeState::*;
        assert_eq!(
            seen,
            [
                Releasing, Releasing, Released, Released, Engaging, Engaging, Engaging, Engaged,
                Engaged
            ]
        );
        // Stopping while releasing: engaged at once; running while engaging: released at once.
        let mut b = BrakeTimer::new(3e-3, 2e-3, 1e-3);
        b.advance(true);
        b.advance(false);
        assert_eq!(b.state(), Engaged);
    }
}
