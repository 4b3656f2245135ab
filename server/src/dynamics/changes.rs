//! The one queue of everything that happens to a simulation at an instant: the events of an
//! events file (`gridsim simulate --events`), a scenario's disturbances and an agent's actions
//! (a Vref set at the present instant).
//!
//! Changes are kept in time order; changes at the same time apply in the order they were queued.
//! A change is due when the simulation time is within [`TIME_EPS_S`] of its time or past it; the
//! due changes are applied at the start of the integration step that starts there
//! ([`super::Simulation::step`]), or before that by [`super::Simulation::apply_due_changes`]
//! (what an episode does before it observes, so that an observation at t sees the disturbance of
//! t). A change in the past applies at the next step.

use super::events::{Event, EventKind};
use super::{SimError, UnitId};

/// A change whose time is within this of the simulation time (s) is due.
pub const TIME_EPS_S: f64 = 1e-9;

/// One change.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    /// A disturbance or set-point change as an events file or a scenario writes it (RAW bus
    /// numbers and ids, resolved when it applies).
    Event(EventKind),
    /// An agent's action: the exciter voltage reference of a generator resolved beforehand,
    /// absolute pu.
    SetVref { unit: UnitId, value: f64 },
}

/// A change and the time at which it applies, s.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedChange {
    pub time: f64,
    pub change: Change,
}

/// A change that could not be applied.
#[derive(Debug, thiserror::Error)]
#[error("at t = {time:.4} s: {source}")]
pub struct ChangeError {
    /// The simulation time at which it was applied, s.
    pub time: f64,
    pub change: Change,
    #[source]
    pub source: SimError,
}

/// Changes still to apply, in time order.
#[derive(Debug, Clone, Default)]
pub struct ChangeQueue {
    items: Vec<TimedChange>,
    /// `items[..next]` have been applied (dropped at the next push).
    next: usize,
}

impl ChangeQueue {
    /// Queues a change after every queued change of the same or an earlier time. Allocates only
    /// when the queue outgrows its buffer.
    pub fn push(&mut self, time: f64, change: Change) {
        self.compact();
        let at = self.items.partition_point(|c| c.time.total_cmp(&time).is_le());
        self.items.insert(at, TimedChange { time, change });
    }

    /// Queues events (the same order as pushing them one by one).
    pub fn schedule(&mut self, events: &[Event]) {
        for e in events {
            self.push(e.time, Change::Event(e.kind.clone()));
        }
    }

    /// Whether a change is due at time `now` (what each integration step asks first: no change is
    /// due at almost every step).
    #[inline]
    pub fn has_due(&self, now: f64) -> bool {
        self.items.get(self.next).is_some_and(|c| c.time <= now + TIME_EPS_S)
    }

    /// Takes the next change off the queue if it is due at time `now`.
    pub fn pop_due(&mut self, now: f64) -> Option<&TimedChange> {
        let k = self.next;
        if self.items.get(k)?.time <= now + TIME_EPS_S {
            self.next += 1;
            Some(&self.items[k])
        } else {
            None
        }
    }

    /// The changes not applied yet, in the order they will apply.
    pub fn pending(&self) -> &[TimedChange] {
        &self.items[self.next..]
    }

    pub fn is_empty(&self) -> bool {
        self.pending().is_empty()
    }

    /// Drops every pending change.
    pub fn clear(&mut self) {
        self.items.clear();
        self.next = 0;
    }

    /// Drops the applied changes (no allocation).
    fn compact(&mut self) {
        if self.next > 0 {
            self.items.drain(..self.next);
            self.next = 0;
        }
    }

    /// Bytes held on the heap (the buffer and the changes' strings).
    pub fn heap_bytes(&self) -> usize {
        crate::heap::vec_bytes_with(&self.items, |c| match &c.change {
            Change::Event(EventKind::TripBranch { circuit, .. }) => circuit.capacity(),
            Change::Event(EventKind::TripGenerator { id, .. } | EventKind::SetVref { id, .. } | EventKind::SetPref { id, .. }) => {
                id.capacity()
            }
            Change::Event(EventKind::ChangeLoad { id, .. }) => id.as_ref().map_or(0, String::capacity),
            Change::Event(EventKind::BusFault { .. } | EventKind::ClearFault { .. }) | Change::SetVref { .. } => 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(bus: u32) -> Change {
        Change::Event(EventKind::BusFault { bus, r: 0.0, x: 0.0 })
    }

    #[test]
    fn changes_keep_time_order_and_queue_order_at_one_time() {
        let mut q = ChangeQueue::default();
        q.push(2.0, fault(1));
        q.push(1.0, fault(2));
        q.push(2.0, fault(3));
        q.push(1.0, fault(4));
        let order: Vec<(f64, u32)> = q
            .pending()
            .iter()
            .map(|c| match c.change {
                Change::Event(EventKind::BusFault { bus, .. }) => (c.time, bus),
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(order, [(1.0, 2), (1.0, 4), (2.0, 1), (2.0, 3)]);
    }

    #[test]
    fn a_change_is_due_within_the_epsilon_and_taken_once() {
        let mut q = ChangeQueue::default();
        q.push(1.0, fault(1));
        q.push(1.0 + 2.0 * TIME_EPS_S, fault(2));
        assert!(q.pop_due(1.0 - 2.0 * TIME_EPS_S).is_none());
        assert_eq!(q.pop_due(1.0 - 0.5 * TIME_EPS_S).map(|c| c.change.clone()), Some(fault(1)));
        assert!(q.pop_due(1.0).is_none(), "the second is 2 eps later");
        assert_eq!(q.pending().len(), 1);
        // A change pushed at the present instant goes after the applied ones and before later ones.
        q.push(1.0, fault(3));
        assert_eq!(q.pending().len(), 2);
        assert_eq!(q.pop_due(1.0).map(|c| c.change.clone()), Some(fault(3)));
        assert_eq!(q.pop_due(5.0).map(|c| c.change.clone()), Some(fault(2)));
        assert!(q.is_empty() && q.pop_due(1e9).is_none());
        q.push(0.0, fault(4));
        assert_eq!(q.pop_due(3.0).map(|c| c.time), Some(0.0), "a change in the past applies at the next chance");
    }

    fn ieee9() -> crate::case::Case {
        use crate::case::{Case, Input};
        Case::load(
            Input::Text { name: "ieee9.raw", text: include_str!("../../../cases/ieee9/ieee9.raw") },
            &[Input::Text { name: "ieee9.dyr", text: include_str!("../../../cases/ieee9/ieee9.dyr") }],
            &Default::default(),
            &Default::default(),
            Default::default(),
        )
        .unwrap()
    }

    /// An action queued at the present instant is the Vref set directly before the next step,
    /// to the bit; an event queued for a later time applies at the step that reaches it, as the
    /// same event applied by hand at that step's start.
    #[test]
    fn queued_changes_are_the_changes_applied_by_hand() {
        let case = ieee9();
        let opts = crate::dynamics::SimOptions::default();
        let (mut queued, mut by_hand) = (case.simulation(&opts).unwrap(), case.simulation(&opts).unwrap());
        let unit = queued.unit_id(2, "1").unwrap();
        let load = EventKind::ChangeLoad { bus: 5, id: None, delta_p_mw: 0.0, delta_q_mvar: 90.0 };
        queued.queue_change(0.5, Change::Event(load.clone()));
        for _ in 0..90 {
            if (by_hand.time() - 0.5).abs() < TIME_EPS_S {
                by_hand.apply(&load).unwrap();
            }
            by_hand.step().unwrap();
            queued.step().unwrap();
        }
        assert!(queued.pending_changes().is_empty());
        assert_eq!(queued.bus_voltages(), by_hand.bus_voltages());
        by_hand.set_vref(unit, 1.1).unwrap();
        queued.queue_change(queued.time(), Change::SetVref { unit, value: 1.1 });
        assert_ne!(queued.signals(unit).vref, 1.1, "queued, not applied yet");
        for _ in 0..60 {
            by_hand.step().unwrap();
            queued.step().unwrap();
        }
        assert_eq!(queued.signals(unit).vref, 1.1);
        assert_eq!(queued.bus_voltages(), by_hand.bus_voltages());
        assert_ne!(queued.bus_voltages(), case.template().bus_voltages(), "the changes moved the voltages");
    }

    /// A change that fails is returned with its error and dropped; the changes after it stay.
    #[test]
    fn a_failed_change_is_reported_and_the_rest_stays_queued() {
        let case = ieee9();
        let mut sim = case.simulation(&crate::dynamics::SimOptions::default()).unwrap();
        let bad = Change::Event(EventKind::TripBranch { from_bus: 4, to_bus: 8, circuit: "1".into() });
        sim.queue_change(0.0, bad.clone());
        sim.queue_change(0.0, fault(7));
        let e = sim.apply_due_changes().unwrap_err();
        assert_eq!(e.change, bad);
        assert!(matches!(e.source, SimError::NotFound { what: "branch", .. }), "{e}");
        assert_eq!(sim.pending_changes().len(), 1);
        sim.apply_due_changes().unwrap();
        assert!(sim.pending_changes().is_empty());
        assert!(sim.bus_voltages()[sim.network().bus_index(7).unwrap()].norm() < 0.01, "the bolted fault at bus 7 applied");
    }
}
