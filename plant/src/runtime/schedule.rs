//! Requests waiting for their control-period boundary: immediate ones (applied at the next
//! boundary) and timed ones (at the first boundary at or after their time). The two have
//! separate capacities, so a full schedule of timed requests never blocks `pause`, `reset`,
//! `clear` or a cancel.

use super::requests::{CancelTarget, Request, RequestError, When};

/// Most timed requests waiting at once.
pub const TIMED_CAPACITY: usize = 64;
/// Most immediate requests waiting for the next boundary at once.
pub const IMMEDIATE_CAPACITY: usize = 256;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    /// 0 for immediate requests.
    id: u32,
    at_s: Option<f64>,
    request: Request,
}

/// The waiting requests, in the order they came.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pending: Vec<Pending>,
    timed: usize,
    next_id: u32,
}

impl Default for Schedule {
    fn default() -> Self {
        Self {
            pending: Vec::with_capacity(TIMED_CAPACITY + IMMEDIATE_CAPACITY),
            timed: 0,
            next_id: 1,
        }
    }
}

impl Schedule {
    /// Queue a request. Returns its id: 0 for an immediate request, else the id a cancel
    /// names.
    pub fn push(&mut self, request: Request, when: When) -> Result<u32, RequestError> {
        let (id, at_s) = match when {
            When::Now => {
                if self.pending.len() - self.timed >= IMMEDIATE_CAPACITY {
                    return Err(RequestError::Busy(IMMEDIATE_CAPACITY));
                }
                (0, None)
            }
            When::At(t) => {
                if self.timed >= TIMED_CAPACITY {
                    return Err(RequestError::ScheduleFull(TIMED_CAPACITY));
                }
                let id = self.next_id;
                self.next_id = self.next_id.checked_add(1).unwrap_or(1);
                self.timed += 1;
                (id, Some(t))
            }
        };
        self.pending.push(Pending { id, at_s, request });
        Ok(id)
    }

    /// Remove scheduled requests. Returns how many were removed.
    pub fn cancel(&mut self, target: CancelTarget) -> Result<usize, RequestError> {
        let before = self.pending.len();
        match target {
            CancelTarget::All => self.pending.retain(|p| p.at_s.is_none()),
            CancelTarget::Id(id) => self.pending.retain(|p| p.at_s.is_none() || p.id != id),
        }
        let removed = before - self.pending.len();
        self.timed -= removed;
        match (target, removed) {
            (CancelTarget::Id(id), 0) => Err(RequestError::UnknownId(id)),
            _ => Ok(removed),
        }
    }

    /// Take the next request due at simulated time `t_s`, in arrival order.
    pub fn next_due(&mut self, t_s: f64) -> Option<Request> {
        let k = self
            .pending
            .iter()
            .position(|p| p.at_s.is_none_or(|at| at <= t_s))?;
        let p = self.pending.remove(k);
        if p.at_s.is_some() {
            self.timed -= 1;
        }
        Some(p.request)
    }

    /// Timed requests waiting.
    #[cfg(test)]
    pub fn timed(&self) -> usize {
        self.timed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_schedule_never_blocks_immediate_requests_and_can_be_cancelled() {
        let mut s = Schedule::default();
        for _ in 0..TIMED_CAPACITY {
            s.push(Request::ClearFaults, When::At(1e6)).unwrap();
        }
        assert_eq!(
            s.push(Request::ClearFaults, When::At(1.0)),
            Err(RequestError::ScheduleFull(TIMED_CAPACITY))
        );
        assert_eq!(s.push(Request::Pause, When::Now), Ok(0));
        assert_eq!(s.next_due(0.0), Some(Request::Pause));
        assert_eq!(s.next_due(0.0), None);
        assert_eq!(s.cancel(CancelTarget::Id(3)), Ok(1));
        assert_eq!(
            s.cancel(CancelTarget::Id(3)),
            Err(RequestError::UnknownId(3))
        );
        assert_eq!(s.cancel(CancelTarget::All), Ok(TIMED_CAPACITY - 1));
        assert_eq!(s.timed(), 0);
        assert!(s.push(Request::Reset, When::At(2.0)).is_ok());
        assert_eq!(s.next_due(1.9), None);
        assert_eq!(s.next_due(2.0), Some(Request::Reset));
    }
}
