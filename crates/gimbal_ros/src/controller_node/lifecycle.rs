//! `lifecycle: true`: the controller as a managed node, with the services
//! and topic of rclcpp_lifecycle (`~/change_state`, `~/get_state`,
//! `~/get_available_states`, `~/get_available_transitions`,
//! `~/get_transition_graph`, `~/transition_event`) over the state machine
//! of [`gimbal_runtime::lifecycle`].
//!
//! What each transition does here: **configure** checks that the control
//! thread takes commands (the parameters were validated at start and are on
//! every set, so there is nothing left to refuse); **activate** enables the
//! effort output; **deactivate**, **cleanup** and **shutdown** disable it
//! (zero effort, adaptation frozen; cleanup also resets the adaptive gains).
//! The endpoints exist from start-up, so tools see the node while it is
//! unconfigured; only the effort is gated: zero in every state but
//! `active`, and `~/enable` is refused outside `active`. A callback whose
//! command cannot be queued fails (back to the start state); the error path
//! (errorprocessing → unconfigured, effort off) is rcl_lifecycle's.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use ros2_client::Publisher;
use tokio::task::JoinHandle;

use crate::common::{NodeError, Startup, publisher, qos, wall_ns};
use crate::controller_node::control::{Inbox, Input, offer};
use crate::msgs::{
    ChangeState, ChangeStateResponse, GetAvailableStates, GetAvailableStatesResponse, GetAvailableTransitions,
    GetAvailableTransitionsResponse, GetState, GetStateResponse, LifecycleState, LifecycleTransition,
    TransitionDescription, TransitionEvent,
};
use crate::qos::{Reliability, TopicQos};
use crate::service::{Server, ServerOf};
use gimbal_runtime::lifecycle::{self, Edge, Lifecycle, Outcome, state_label, transition_label};

/// The lifecycle servers and the transition event publisher.
pub(super) struct LifecycleNode {
    change: ServerOf<ChangeState>,
    get: ServerOf<GetState>,
    states: ServerOf<GetAvailableStates>,
    transitions: ServerOf<GetAvailableTransitions>,
    graph: ServerOf<GetAvailableTransitions>,
    events: Publisher<TransitionEvent>,
    /// Whether the node is `active` (read by `~/enable`).
    pub(super) active: Arc<AtomicBool>,
}

fn ros_state(id: u8) -> LifecycleState {
    LifecycleState { id, label: state_label(id).into() }
}

fn description(e: &Edge) -> TransitionDescription {
    TransitionDescription {
        transition: LifecycleTransition { id: e.transition, label: transition_label(e.transition).into() },
        start_state: ros_state(e.start),
        goal_state: ros_state(e.goal),
    }
}

impl LifecycleNode {
    /// Creates the five servers and `~/transition_event` (reliable, keep last 10).
    pub(super) fn create(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
    ) -> Result<Self, NodeError> {
        Ok(Self {
            change: Server::of::<ChangeState>(node, ctx, st, "~/change_state")?,
            get: Server::of::<GetState>(node, ctx, st, "~/get_state")?,
            states: Server::of::<GetAvailableStates>(node, ctx, st, "~/get_available_states")?,
            transitions: Server::of::<GetAvailableTransitions>(node, ctx, st, "~/get_available_transitions")?,
            graph: Server::of::<GetAvailableTransitions>(node, ctx, st, "~/get_transition_graph")?,
            events: publisher(
                node,
                st,
                "~/transition_event",
                &qos(TopicQos { reliability: Reliability::Reliable, depth: 10 }),
            )?,
            active: Arc::new(AtomicBool::new(false)),
        })
    }

    /// One task per server; the machine starts unconfigured with the effort off.
    pub(super) fn spawn(
        self,
        rt: &tokio::runtime::Runtime,
        tx: &Inbox,
        dropped: &Arc<AtomicU64>,
    ) -> Vec<JoinHandle<()>> {
        let machine = Arc::new(Mutex::new(Lifecycle::new()));
        let lock = |m: &Mutex<Lifecycle>| -> Lifecycle { m.lock().map(|g| g.clone()).unwrap_or_default() };
        let mut tasks = Vec::new();
        {
            let (m, tx, dropped, active, srv, events) = (
                Arc::clone(&machine),
                tx.clone(),
                Arc::clone(dropped),
                Arc::clone(&self.active),
                self.change,
                self.events,
            );
            tasks.push(rt.spawn(async move {
                srv.serve(|req| {
                    let result = change(&m, &tx, &dropped, &active, &events, req.transition.id, &req.transition.label);
                    std::future::ready(ChangeStateResponse { success: result })
                })
                .await;
            }));
        }
        {
            let (m, srv) = (Arc::clone(&machine), self.get);
            tasks.push(rt.spawn(async move {
                srv.serve(|_| std::future::ready(GetStateResponse { current_state: ros_state(lock(&m).current()) }))
                    .await;
            }));
        }
        {
            let srv = self.states;
            tasks.push(rt.spawn(async move {
                srv.serve(|_| {
                    use lifecycle::state as s;
                    let all = [
                        s::UNKNOWN,
                        s::UNCONFIGURED,
                        s::INACTIVE,
                        s::ACTIVE,
                        s::FINALIZED,
                        s::CONFIGURING,
                        s::CLEANINGUP,
                        s::SHUTTINGDOWN,
                        s::ACTIVATING,
                        s::DEACTIVATING,
                        s::ERRORPROCESSING,
                    ];
                    std::future::ready(GetAvailableStatesResponse {
                        available_states: all.iter().map(|&i| ros_state(i)).collect(),
                    })
                })
                .await;
            }));
        }
        {
            let (m, srv) = (Arc::clone(&machine), self.transitions);
            tasks.push(rt.spawn(async move {
                srv.serve(|_| {
                    std::future::ready(GetAvailableTransitionsResponse {
                        available_transitions: lock(&m).available().iter().map(description).collect(),
                    })
                })
                .await;
            }));
        }
        {
            let srv = self.graph;
            tasks.push(rt.spawn(async move {
                srv.serve(|_| {
                    std::future::ready(GetAvailableTransitionsResponse {
                        available_transitions: lifecycle::graph().iter().map(description).collect(),
                    })
                })
                .await;
            }));
        }
        tasks
    }
}

/// Runs one change_state request: resolves it, runs the callbacks, publishes
/// each step on `~/transition_event`; true when the goal state was reached.
fn change(
    machine: &Mutex<Lifecycle>,
    tx: &Inbox,
    dropped: &Arc<AtomicU64>,
    active: &AtomicBool,
    events: &Publisher<TransitionEvent>,
    id: u8,
    label: &str,
) -> bool {
    let Ok(mut m) = machine.lock() else { return false };
    let edge = match m.resolve(id, label) {
        Ok(e) => e,
        Err(e) => {
            log::warn!("~/change_state: {e}");
            return false;
        }
    };
    let command = |input: Input| offer(tx, input, "~/change_state", dropped);
    // Enabling waits for the control thread's answer (it may refuse: stale
    // inputs, calibration running, the payload moving); a refusal fails the
    // transition, which then returns to its start state.
    let enable = |on: bool| {
        let (reply, answer) = futures::channel::oneshot::channel();
        if !command(Input::Enable(on, reply)) {
            return false;
        }
        match futures::executor::block_on(answer) {
            Ok(Ok(())) => true,
            Ok(Err(e)) => {
                log::warn!("lifecycle: enable({on}) refused: {e}");
                false
            }
            Err(_) => false,
        }
    };
    let (steps, ok) = m.run(
        edge,
        |transition_state| {
            use lifecycle::state as s;
            let queued = match transition_state {
                s::CONFIGURING => true,
                s::ACTIVATING => enable(true),
                s::DEACTIVATING | s::SHUTTINGDOWN => enable(false),
                s::CLEANINGUP => enable(false) && command(Input::Reset),
                _ => false,
            };
            if queued { Outcome::Success } else { Outcome::Failure }
        },
        || if enable(false) { Outcome::Success } else { Outcome::Error },
    );
    active.store(m.is_active(), Ordering::SeqCst);
    let stamp = u64::try_from(wall_ns()).unwrap_or(0);
    for e in &steps {
        let d = description(e);
        let ev = TransitionEvent {
            timestamp: stamp,
            transition: d.transition,
            start_state: d.start_state,
            goal_state: d.goal_state,
        };
        if let Err(err) = events.publish(ev) {
            log::warn!("~/transition_event: publish failed: {err:?}");
        }
    }
    log::info!(
        "lifecycle: {} -> {} ({})",
        state_label(edge.start),
        state_label(m.current()),
        if ok { "done" } else { "not reached" }
    );
    ok
}
