//! The ROS 2 managed-node state machine as `rcl_lifecycle` defines it (the
//! one `rclcpp_lifecycle` and `rclpy.lifecycle` run): primary states
//! unconfigured, inactive, active, finalized; transition states configuring,
//! cleaningup, shuttingdown, activating, deactivating, errorprocessing; the
//! same ids and labels, so `ros2 lifecycle` and rclpy's lifecycle client see
//! what they see from an rclcpp node. Pure logic: the node runs the
//! callbacks (configure validates, activate enables the effort output,
//! deactivate zeroes it) and publishes each step as a transition event.

/// `lifecycle_msgs/msg/State` ids.
pub mod state {
    /// PRIMARY_STATE_UNKNOWN.
    pub const UNKNOWN: u8 = 0;
    /// PRIMARY_STATE_UNCONFIGURED.
    pub const UNCONFIGURED: u8 = 1;
    /// PRIMARY_STATE_INACTIVE.
    pub const INACTIVE: u8 = 2;
    /// PRIMARY_STATE_ACTIVE.
    pub const ACTIVE: u8 = 3;
    /// PRIMARY_STATE_FINALIZED.
    pub const FINALIZED: u8 = 4;
    /// TRANSITION_STATE_CONFIGURING.
    pub const CONFIGURING: u8 = 10;
    /// TRANSITION_STATE_CLEANINGUP.
    pub const CLEANINGUP: u8 = 11;
    /// TRANSITION_STATE_SHUTTINGDOWN.
    pub const SHUTTINGDOWN: u8 = 12;
    /// TRANSITION_STATE_ACTIVATING.
    pub const ACTIVATING: u8 = 13;
    /// TRANSITION_STATE_DEACTIVATING.
    pub const DEACTIVATING: u8 = 14;
    /// TRANSITION_STATE_ERRORPROCESSING.
    pub const ERRORPROCESSING: u8 = 15;
}

/// `lifecycle_msgs/msg/Transition` ids.
pub mod transition {
    /// TRANSITION_CREATE.
    pub const CREATE: u8 = 0;
    /// TRANSITION_CONFIGURE.
    pub const CONFIGURE: u8 = 1;
    /// TRANSITION_CLEANUP.
    pub const CLEANUP: u8 = 2;
    /// TRANSITION_ACTIVATE.
    pub const ACTIVATE: u8 = 3;
    /// TRANSITION_DEACTIVATE.
    pub const DEACTIVATE: u8 = 4;
    /// TRANSITION_UNCONFIGURED_SHUTDOWN.
    pub const UNCONFIGURED_SHUTDOWN: u8 = 5;
    /// TRANSITION_INACTIVE_SHUTDOWN.
    pub const INACTIVE_SHUTDOWN: u8 = 6;
    /// TRANSITION_ACTIVE_SHUTDOWN.
    pub const ACTIVE_SHUTDOWN: u8 = 7;
    /// TRANSITION_DESTROY.
    pub const DESTROY: u8 = 8;
    /// TRANSITION_ON_CONFIGURE_SUCCESS (failure +1, error +2; likewise below).
    pub const ON_CONFIGURE_SUCCESS: u8 = 10;
    /// TRANSITION_ON_CLEANUP_SUCCESS.
    pub const ON_CLEANUP_SUCCESS: u8 = 20;
    /// TRANSITION_ON_ACTIVATE_SUCCESS.
    pub const ON_ACTIVATE_SUCCESS: u8 = 30;
    /// TRANSITION_ON_DEACTIVATE_SUCCESS.
    pub const ON_DEACTIVATE_SUCCESS: u8 = 40;
    /// TRANSITION_ON_SHUTDOWN_SUCCESS.
    pub const ON_SHUTDOWN_SUCCESS: u8 = 50;
    /// TRANSITION_ON_ERROR_SUCCESS.
    pub const ON_ERROR_SUCCESS: u8 = 60;
}

/// rcl_lifecycle's label of a state id.
#[must_use]
pub fn state_label(id: u8) -> &'static str {
    match id {
        state::UNCONFIGURED => "unconfigured",
        state::INACTIVE => "inactive",
        state::ACTIVE => "active",
        state::FINALIZED => "finalized",
        state::CONFIGURING => "configuring",
        state::CLEANINGUP => "cleaningup",
        state::SHUTTINGDOWN => "shuttingdown",
        state::ACTIVATING => "activating",
        state::DEACTIVATING => "deactivating",
        state::ERRORPROCESSING => "errorprocessing",
        _ => "unknown",
    }
}

/// rcl_lifecycle's label of a transition id.
#[must_use]
pub fn transition_label(id: u8) -> &'static str {
    match id {
        transition::CREATE => "create",
        transition::CONFIGURE => "configure",
        transition::CLEANUP => "cleanup",
        transition::ACTIVATE => "activate",
        transition::DEACTIVATE => "deactivate",
        transition::UNCONFIGURED_SHUTDOWN | transition::INACTIVE_SHUTDOWN | transition::ACTIVE_SHUTDOWN => "shutdown",
        transition::DESTROY => "destroy",
        x if (10..=62).contains(&x) && x % 10 == 0 => "transition_success",
        x if (10..=62).contains(&x) && x % 10 == 1 => "transition_failure",
        x if (10..=62).contains(&x) && x % 10 == 2 => "transition_error",
        _ => "unknown",
    }
}

/// One edge of the graph: `transition` takes `start` to `goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    /// Transition id.
    pub transition: u8,
    /// Start state id.
    pub start: u8,
    /// Goal state id.
    pub goal: u8,
}

/// The whole graph as rcl_lifecycle's default state machine has it.
#[must_use]
pub fn graph() -> Vec<Edge> {
    use state as s;
    use transition as t;
    let e = |transition, start, goal| Edge { transition, start, goal };
    let mut g = vec![
        e(t::CONFIGURE, s::UNCONFIGURED, s::CONFIGURING),
        e(t::UNCONFIGURED_SHUTDOWN, s::UNCONFIGURED, s::SHUTTINGDOWN),
        e(t::CLEANUP, s::INACTIVE, s::CLEANINGUP),
        e(t::ACTIVATE, s::INACTIVE, s::ACTIVATING),
        e(t::INACTIVE_SHUTDOWN, s::INACTIVE, s::SHUTTINGDOWN),
        e(t::DEACTIVATE, s::ACTIVE, s::DEACTIVATING),
        e(t::ACTIVE_SHUTDOWN, s::ACTIVE, s::SHUTTINGDOWN),
    ];
    // From each transition state: success, failure, error.
    for (base, from, ok, fail) in [
        (t::ON_CONFIGURE_SUCCESS, s::CONFIGURING, s::INACTIVE, s::UNCONFIGURED),
        (t::ON_CLEANUP_SUCCESS, s::CLEANINGUP, s::UNCONFIGURED, s::INACTIVE),
        (t::ON_SHUTDOWN_SUCCESS, s::SHUTTINGDOWN, s::FINALIZED, s::FINALIZED),
        (t::ON_ACTIVATE_SUCCESS, s::ACTIVATING, s::ACTIVE, s::INACTIVE),
        (t::ON_DEACTIVATE_SUCCESS, s::DEACTIVATING, s::INACTIVE, s::ACTIVE),
        (t::ON_ERROR_SUCCESS, s::ERRORPROCESSING, s::UNCONFIGURED, s::FINALIZED),
    ] {
        g.push(e(base, from, ok));
        g.push(e(base + 1, from, fail));
        g.push(e(base + 2, from, if from == s::ERRORPROCESSING { s::FINALIZED } else { s::ERRORPROCESSING }));
    }
    g
}

/// What a transition's callback returned (rclcpp_lifecycle's
/// `CallbackReturn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// SUCCESS: on to the goal.
    Success,
    /// FAILURE: back to the start state.
    Failure,
    /// ERROR: to errorprocessing.
    Error,
}

/// Why a change_state request was refused (no state changed).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LifecycleError {
    /// Not a transition from the current state.
    #[error("transition {id} ({label:?}) is not available in state {state}")]
    Unavailable {
        /// The id asked for.
        id: u8,
        /// The label asked for.
        label: String,
        /// The current state's label.
        state: &'static str,
    },
}

/// The machine: the current primary state.
#[derive(Debug, Clone)]
pub struct Lifecycle {
    current: u8,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Self { current: state::UNCONFIGURED }
    }
}

impl Lifecycle {
    /// Unconfigured, as a node starts.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The current state id.
    #[must_use]
    pub fn current(&self) -> u8 {
        self.current
    }

    /// Whether the node is active (the only state with effort output).
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.current == state::ACTIVE
    }

    /// The transitions available now (from the current state).
    #[must_use]
    pub fn available(&self) -> Vec<Edge> {
        graph().into_iter().filter(|e| e.start == self.current).collect()
    }

    /// The request's transition: by id, or by label when the id is 0
    /// (TRANSITION_CREATE), as rclcpp_lifecycle resolves it.
    ///
    /// # Errors
    /// [`LifecycleError::Unavailable`] when it does not start here.
    pub fn resolve(&self, id: u8, label: &str) -> Result<Edge, LifecycleError> {
        let found = self.available().into_iter().find(|e| {
            if id == transition::CREATE && !label.is_empty() {
                transition_label(e.transition) == label
            } else {
                e.transition == id
            }
        });
        found.ok_or_else(|| LifecycleError::Unavailable {
            id,
            label: label.to_owned(),
            state: state_label(self.current),
        })
    }

    /// Runs `edge` (from [`Self::resolve`]): `callback(transition state)`
    /// decides the outcome; an error runs `on_error` in errorprocessing.
    /// Returns every step taken (for transition events) and whether the
    /// goal was reached.
    pub fn run(
        &mut self,
        edge: Edge,
        mut callback: impl FnMut(u8) -> Outcome,
        mut on_error: impl FnMut() -> Outcome,
    ) -> (Vec<Edge>, bool) {
        let mut steps = vec![edge];
        let transition_state = edge.goal;
        let outcome = callback(transition_state);
        let base = graph()
            .into_iter()
            .find(|e| e.start == transition_state && e.transition % 10 == 0)
            .map_or(0, |e| e.transition);
        let id = base
            + match outcome {
                Outcome::Success => 0,
                Outcome::Failure => 1,
                Outcome::Error => 2,
            };
        let next = graph().into_iter().find(|e| e.start == transition_state && e.transition == id);
        let Some(next) = next else {
            return (steps, false);
        };
        steps.push(next);
        if next.goal == state::ERRORPROCESSING {
            let o = on_error();
            let id = transition::ON_ERROR_SUCCESS
                + match o {
                    Outcome::Success => 0,
                    Outcome::Failure => 1,
                    Outcome::Error => 2,
                };
            if let Some(e) = graph().into_iter().find(|e| e.start == state::ERRORPROCESSING && e.transition == id) {
                steps.push(e);
                self.current = e.goal;
            }
            return (steps, false);
        }
        self.current = next.goal;
        (steps, outcome == Outcome::Success)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configure_activate_deactivate_cleanup_shutdown() {
        let mut l = Lifecycle::new();
        assert_eq!(l.current(), state::UNCONFIGURED);
        let ids = |l: &Lifecycle| l.available().iter().map(|e| e.transition).collect::<Vec<_>>();
        assert_eq!(ids(&l), vec![transition::CONFIGURE, transition::UNCONFIGURED_SHUTDOWN]);
        let e = l.resolve(0, "configure").unwrap();
        let (steps, ok) =
            l.run(e, |s| if s == state::CONFIGURING { Outcome::Success } else { Outcome::Error }, || Outcome::Success);
        assert!(ok);
        assert_eq!(steps.len(), 2);
        assert_eq!((steps[1].transition, steps[1].start, steps[1].goal), (10, state::CONFIGURING, state::INACTIVE));
        assert!(!l.is_active());
        let (_, ok) = l.run(l.resolve(transition::ACTIVATE, "").unwrap(), |_| Outcome::Success, || Outcome::Success);
        assert!(ok && l.is_active());
        assert!(l.resolve(transition::CONFIGURE, "").is_err(), "configure is not available when active");
        let (_, ok) = l.run(l.resolve(0, "deactivate").unwrap(), |_| Outcome::Success, || Outcome::Success);
        assert!(ok && l.current() == state::INACTIVE);
        let (_, ok) = l.run(l.resolve(0, "cleanup").unwrap(), |_| Outcome::Success, || Outcome::Success);
        assert!(ok && l.current() == state::UNCONFIGURED);
        let e = l.resolve(0, "shutdown").unwrap();
        assert_eq!(e.transition, transition::UNCONFIGURED_SHUTDOWN);
        let (_, ok) = l.run(e, |_| Outcome::Success, || Outcome::Success);
        assert!(ok && l.current() == state::FINALIZED);
        assert!(l.available().is_empty());
    }

    #[test]
    fn failure_returns_and_error_goes_through_errorprocessing() {
        let mut l = Lifecycle::new();
        let (steps, ok) =
            l.run(l.resolve(transition::CONFIGURE, "").unwrap(), |_| Outcome::Failure, || Outcome::Success);
        assert!(!ok && l.current() == state::UNCONFIGURED);
        assert_eq!(steps[1].transition, 11);
        let (steps, ok) = l.run(l.resolve(transition::CONFIGURE, "").unwrap(), |_| Outcome::Error, || Outcome::Success);
        assert!(!ok);
        let path: Vec<u8> = steps.iter().map(|e| e.goal).collect();
        assert_eq!(path, vec![state::CONFIGURING, state::ERRORPROCESSING, state::UNCONFIGURED]);
        assert_eq!(transition_label(steps[2].transition), "transition_success");
        let err = l.resolve(transition::ACTIVATE, "").unwrap_err();
        assert!(err.to_string().contains("not available in state unconfigured"), "{err}");
    }

    #[test]
    fn labels_are_rcl_lifecycles() {
        assert_eq!(state_label(state::ERRORPROCESSING), "errorprocessing");
        assert_eq!(transition_label(transition::ACTIVE_SHUTDOWN), "shutdown");
        assert_eq!(transition_label(41), "transition_failure");
        assert_eq!(graph().len(), 7 + 18);
    }
}
