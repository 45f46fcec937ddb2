//! Pointing at a place from ROS: the frame check of `setpoint/point` and the
//! action `~/point_at` (`gimbal_fsmc/action/PointAt`).
//!
//! The world frame is the one `vehicle/odometry` gives its pose in (its
//! `header.frame_id`): a place in any other frame, or before any odometry
//! named it, is refused with both names. The control thread keeps it
//! ([`PointState`]); the action's services and topics run on the tokio
//! runtime ([`PointAction`]) and reach the control thread through its
//! input queue like every other request.
//!
//! The goal's life:
//!
//! - **send_goal**: refused (logged with the reason, and the reason is the
//!   result a `get_result` for it returns) when the target is not finite,
//!   in another frame, out of the joints' soft limits (the joint is named),
//!   or there is no fresh vehicle pose; else in force at once, replacing
//!   the goal before (aborted, "replaced by a newer goal").
//! - **feedback** at 20 Hz: the angle between the estimate's camera axis and
//!   the line of sight.
//! - It **ends** when canceled (the command in force before the goal comes
//!   back, as a new setpoint would: no jump, the controller's references
//!   are continuous); when a setpoint on a `setpoint/*` topic or a newer goal
//!   replaces it (aborted); or, with `tolerance_rad` > 0, once the error is
//!   within it (succeeded; the pointing stays in force until another
//!   command). With `tolerance_rad` = 0 it runs until canceled or replaced:
//!   tracking a place from a moving vehicle has no natural end.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rustdds::no_key::DataWriter;
use rustdds::serialization::CDRSerializerAdapter;
use rustdds::{StatusEvented, TopicKind};
use tokio::sync::Notify;
use tokio::task::JoinHandle;

use super::control::{Inbox, Input, offer};
use crate::common::{NodeClock, NodeError, Startup, mw};
use crate::msgs::{
    CancelGoalRequest, CancelGoalResponse, GoalInfo, GoalStatus, GoalStatusArray, PointAtFeedback,
    PointAtFeedbackMessage, PointAtGetResultRequest, PointAtGetResultResponse, PointAtResult, PointAtSendGoalRequest,
    PointAtSendGoalResponse, Time, Uuid, cancel_code, goal_status, point_at_types,
};
use crate::service::Server;
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::Command;

/// Feedback period: 20 Hz.
pub const FEEDBACK_PERIOD: Duration = Duration::from_millis(50);

/// Goals kept for `get_result` and the status topic (the oldest ended one
/// goes first).
const KEPT_GOALS: usize = 16;

/// What the control thread shares with the action's tasks.
#[derive(Debug)]
pub(crate) struct PointShared {
    /// The token of the goal whose command is in force (0: none).
    active: AtomicU64,
    /// The pointing error of the last step, rad (f64 bits; NaN: not pointing).
    error_bits: AtomicU64,
}

impl PointShared {
    /// Nothing in force.
    pub(crate) fn new() -> Arc<Self> {
        Arc::new(Self { active: AtomicU64::new(0), error_bits: AtomicU64::new(f64::NAN.to_bits()) })
    }

    /// After each step: the pointing error for the feedback.
    pub(crate) fn after_step(&self, rt: &ControllerRuntime) {
        let e = rt.pointing_error_rad().unwrap_or(f64::NAN);
        self.error_bits.store(e.to_bits(), Ordering::Release);
    }

    fn active(&self) -> u64 {
        self.active.load(Ordering::Acquire)
    }

    fn error_rad(&self) -> Option<f64> {
        let e = f64::from_bits(self.error_bits.load(Ordering::Acquire));
        e.is_finite().then_some(e)
    }
}

/// The control thread's side: the world frame, and the goal in force with
/// the command before it.
#[derive(Debug)]
pub(crate) struct PointState {
    shared: Arc<PointShared>,
    /// The odometry's `header.frame_id` (None: no odometry yet).
    world: Option<String>,
    /// The goal in force (token) and the command before it.
    goal: Option<(u64, Command)>,
}

impl PointState {
    /// No world frame yet, no goal.
    pub(crate) fn new(shared: Arc<PointShared>) -> Self {
        Self { shared, world: None, goal: None }
    }

    /// The odometry named its world frame `frame` (kept without a copy when
    /// unchanged: this runs per odometry message on the control thread).
    pub(crate) fn world_frame(&mut self, frame: String) {
        if self.world.as_deref() != Some(frame.as_str()) {
            self.world = Some(frame);
        }
    }

    /// Ok when `frame` is the world frame; else the world frame's name (or
    /// why there is none), for the refusal.
    pub(crate) fn check_frame(&self, frame: &str) -> Result<(), String> {
        match &self.world {
            Some(w) if w == frame => Ok(()),
            Some(w) => Err(format!("'{w}'")),
            None => Err("none yet: no vehicle/odometry received".to_owned()),
        }
    }

    /// A setpoint topic's sample arrived: the goal in force (if any) is
    /// replaced; the action's task sees it and aborts the goal.
    pub(crate) fn replaced_by_setpoint(&mut self) {
        if self.goal.take().is_some() {
            self.shared.active.store(0, Ordering::Release);
        }
    }

    /// Checks goal `token` and puts it in force.
    ///
    /// # Errors
    /// Why it is refused (frame, reach, input checks).
    pub(crate) fn start_goal(
        &mut self,
        rt: &mut ControllerRuntime,
        token: u64,
        target: [f64; 3],
        frame: &str,
        now_ns: i64,
    ) -> Result<(), String> {
        self.check_frame(frame).map_err(|expected| {
            format!("target.header.frame_id = '{frame}' is not the world frame of vehicle/odometry ({expected})")
        })?;
        rt.point_reachable(target, now_ns).map_err(|e| e.to_string())?;
        // A goal replacing a goal: cancelling the new one goes back to the
        // command before both.
        let previous = self.goal.map_or_else(|| rt.command(), |(_, p)| p);
        rt.on_point_setpoint(0, target, now_ns).map_err(|e| e.to_string())?;
        self.goal = Some((token, previous));
        self.shared.active.store(token, Ordering::Release);
        Ok(())
    }

    /// Goal `token` ended: with `restore` (canceled) the command before it
    /// is put back; without (succeeded) its pointing stays in force as a
    /// plain command. Nothing when another command replaced it already.
    pub(crate) fn end_goal(&mut self, rt: &mut ControllerRuntime, token: u64, restore: bool, now_ns: i64) {
        let Some((t, previous)) = self.goal else { return };
        if t != token {
            return;
        }
        self.goal = None;
        self.shared.active.store(0, Ordering::Release);
        if restore && let Err(e) = rt.restore_command(previous, now_ns) {
            log::warn!("~/point_at: the command before the goal could not be restored: {e}");
        }
    }
}

/// One goal the action server knows.
#[derive(Debug, Clone)]
struct Goal {
    info: GoalInfo,
    token: u64,
    status: i8,
    tolerance_rad: f64,
    result: PointAtResult,
}

impl Goal {
    fn ended(&self) -> bool {
        matches!(self.status, goal_status::SUCCEEDED | goal_status::CANCELED | goal_status::ABORTED)
    }
}

/// The goals, and a wake-up for the result requests waiting on them.
#[derive(Default)]
struct Book {
    goals: Mutex<Vec<Goal>>,
    changed: Notify,
    next_token: AtomicU64,
}

impl Book {
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Goal>> {
        match self.goals.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        }
    }

    /// Adds `goal`, dropping the oldest ended goals beyond [`KEPT_GOALS`].
    fn add(goals: &mut Vec<Goal>, goal: Goal) {
        goals.push(goal);
        while goals.len() > KEPT_GOALS {
            match goals.iter().position(Goal::ended) {
                Some(i) => {
                    goals.remove(i);
                }
                None => break,
            }
        }
    }

    fn status_array(goals: &[Goal]) -> GoalStatusArray {
        GoalStatusArray {
            status_list: goals.iter().map(|g| GoalStatus { goal_info: g.info, status: g.status }).collect(),
        }
    }
}

/// Ends `g` with `status` and `message`, its final error the last one seen.
fn end(g: &mut Goal, status: i8, error_rad: Option<f64>, message: &str) {
    g.status = status;
    g.result = PointAtResult { final_error_rad: error_rad.unwrap_or(f64::NAN), message: message.to_owned() };
    log::info!("~/point_at: goal {} {message}", hex(&g.info.goal_id));
}

fn hex(id: &Uuid) -> String {
    id.uuid.iter().map(|b| format!("{b:02x}")).collect()
}

/// `~/point_at`'s three services and two topics.
pub(super) struct PointAction {
    send_goal: Server<PointAtSendGoalRequest, PointAtSendGoalResponse>,
    cancel: Server<CancelGoalRequest, CancelGoalResponse>,
    result: Server<PointAtGetResultRequest, PointAtGetResultResponse>,
    feedback: DataWriter<PointAtFeedbackMessage, CDRSerializerAdapter<PointAtFeedbackMessage>>,
    status: ros2_client::Publisher<GoalStatusArray>,
}

impl PointAction {
    /// The endpoints under `~/point_at/_action/`, as rcl_action names them
    /// (services with the services' QoS; feedback reliable, keep last 10;
    /// status reliable, transient local, keep last 1).
    pub(super) fn create(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
    ) -> Result<Self, NodeError> {
        use point_at_types as t;
        let base = "~/point_at/_action";
        let send_goal = Server::with_types(
            node,
            ctx,
            st,
            &format!("{base}/send_goal"),
            t::SEND_GOAL_REQUEST,
            t::SEND_GOAL_RESPONSE,
        )?;
        let cancel =
            Server::with_types(node, ctx, st, &format!("{base}/cancel_goal"), t::CANCEL_REQUEST, t::CANCEL_RESPONSE)?;
        let result = Server::with_types(
            node,
            ctx,
            st,
            &format!("{base}/get_result"),
            t::GET_RESULT_REQUEST,
            t::GET_RESULT_RESPONSE,
        )?;
        // The feedback's type is in the action's namespace
        // (`gimbal_fsmc::action::dds_::PointAt_FeedbackMessage_`), which
        // ros2-client's topic types cannot name: a RustDDS writer.
        let feedback_qos = crate::common::service_qos();
        let dds_qos: rustdds::QosPolicies = (&feedback_qos).into();
        let name = st.name(&format!("{base}/feedback"))?;
        let topic = ctx
            .domain_participant()
            .create_topic(
                name.to_dds_name("rt", &st.ros_node_name()?, ""),
                "gimbal_fsmc::action::dds_::PointAt_FeedbackMessage_".to_owned(),
                &dds_qos,
                TopicKind::NoKey,
            )
            .map_err(mw)?;
        let feedback = ctx
            .domain_participant()
            .create_publisher(&dds_qos)
            .map_err(mw)?
            .create_datawriter_no_key::<PointAtFeedbackMessage, CDRSerializerAdapter<PointAtFeedbackMessage>>(
                &topic,
                Some(dds_qos.clone()),
            )
            .map_err(mw)?;
        let status_qos = ros2_client::QosProfile::publisher_default()
            .durability(ros2_client::qos::Durability::TransientLocal)
            .history(ros2_client::qos::History::KeepLast { depth: 1 });
        let status = crate::common::publisher(node, st, &format!("{base}/status"), &status_qos)?;
        Ok(Self { send_goal, cancel, result, feedback, status })
    }

    /// The action's tasks: the three services and the 20 Hz feedback.
    pub(super) fn spawn(
        self,
        rt: &tokio::runtime::Runtime,
        tx: &Inbox,
        dropped: &Arc<AtomicU64>,
        shared: Arc<PointShared>,
        clock: NodeClock,
    ) -> Vec<JoinHandle<()>> {
        let book = Arc::new(Book { next_token: AtomicU64::new(1), ..Book::default() });
        let status = Arc::new(self.status);
        let publish_status = {
            let status = Arc::clone(&status);
            move |goals: &[Goal]| {
                if let Err(e) = status.publish(Book::status_array(goals)) {
                    log::warn!("~/point_at: status not published: {e:?}");
                }
            }
        };
        let mut tasks = Vec::new();
        {
            let (tx, dropped, book, shared, clock, publish_status) = (
                tx.clone(),
                Arc::clone(dropped),
                Arc::clone(&book),
                Arc::clone(&shared),
                clock.clone(),
                publish_status.clone(),
            );
            let srv = self.send_goal;
            tasks.push(rt.spawn(async move {
                srv.serve(|req| {
                    let (tx, dropped, book, shared, clock, publish_status) = (
                        tx.clone(),
                        Arc::clone(&dropped),
                        Arc::clone(&book),
                        Arc::clone(&shared),
                        clock.clone(),
                        publish_status.clone(),
                    );
                    async move { send_goal(req, &tx, &dropped, &book, &shared, &clock, &publish_status).await }
                })
                .await;
            }));
        }
        {
            let (tx, dropped, book, shared, publish_status) =
                (tx.clone(), Arc::clone(dropped), Arc::clone(&book), Arc::clone(&shared), publish_status.clone());
            let srv = self.cancel;
            tasks.push(rt.spawn(async move {
                srv.serve(|req| {
                    let r = cancel(&req, &tx, &dropped, &book, &shared, &publish_status);
                    std::future::ready(r)
                })
                .await;
            }));
        }
        {
            let book = Arc::clone(&book);
            let srv = self.result;
            tasks.push(rt.spawn(async move {
                srv.serve_concurrently(|req| {
                    let book = Arc::clone(&book);
                    async move { result_of(&req.goal_id, &book).await }
                })
                .await;
            }));
        }
        {
            let (tx, dropped, feedback) = (tx.clone(), Arc::clone(dropped), self.feedback);
            tasks.push(rt.spawn(async move {
                let mut tick = tokio::time::interval(FEEDBACK_PERIOD);
                tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
                loop {
                    tick.tick().await;
                    // The match statuses are not used; drain them.
                    while feedback.try_recv_status().is_some() {}
                    feedback_step(&feedback, &tx, &dropped, &book, &shared, &publish_status);
                }
            }));
        }
        tasks
    }
}

async fn send_goal(
    req: PointAtSendGoalRequest,
    tx: &Inbox,
    dropped: &AtomicU64,
    book: &Book,
    shared: &PointShared,
    clock: &NodeClock,
    publish_status: &impl Fn(&[Goal]),
) -> PointAtSendGoalResponse {
    let stamp = Time::from_nanos(clock.now_ns());
    let info = GoalInfo { goal_id: req.goal_id, stamp };
    let (p, frame) = (req.goal.target.point, req.goal.target.header.frame_id);
    let tolerance = req.goal.tolerance_rad;
    let token = book.next_token.fetch_add(1, Ordering::Relaxed);
    let verdict = if !(tolerance.is_finite() && tolerance >= 0.0) {
        Err(format!("tolerance_rad = {tolerance} is not a finite angle >= 0"))
    } else {
        let (reply, answer) = futures::channel::oneshot::channel();
        let input = Input::PointGoal { token, target: [p.x, p.y, p.z], frame, reply };
        if offer(tx, input, "~/point_at", dropped) {
            answer.await.unwrap_or_else(|_| Err("the control thread stopped".to_owned()))
        } else {
            Err("control thread input queue full; try again".to_owned())
        }
    };
    let error = shared.error_rad();
    let mut goals = book.lock();
    let accepted = verdict.is_ok();
    let mut goal = Goal {
        info,
        token,
        status: goal_status::EXECUTING,
        tolerance_rad: tolerance,
        result: PointAtResult::default(),
    };
    match verdict {
        Ok(()) => {
            for g in goals.iter_mut().filter(|g| !g.ended()) {
                end(g, goal_status::ABORTED, error, "ended: replaced by a newer goal");
            }
            log::info!("~/point_at: goal {} accepted: ({}, {}, {}) m", hex(&info.goal_id), p.x, p.y, p.z);
        }
        Err(reason) => {
            log::warn!("~/point_at: goal {} refused: {reason}", hex(&info.goal_id));
            goal.status = goal_status::ABORTED;
            goal.result = PointAtResult { final_error_rad: f64::NAN, message: format!("refused: {reason}") };
        }
    }
    Book::add(&mut goals, goal);
    publish_status(&goals);
    drop(goals);
    book.changed.notify_waiters();
    PointAtSendGoalResponse { accepted, stamp }
}

fn cancel(
    req: &CancelGoalRequest,
    tx: &Inbox,
    dropped: &AtomicU64,
    book: &Book,
    shared: &PointShared,
    publish_status: &impl Fn(&[Goal]),
) -> CancelGoalResponse {
    let (id, stamp) = (req.goal_info.goal_id, req.goal_info.stamp);
    let (any_id, any_time) = (id == Uuid::default(), stamp == Time::default());
    let mut goals = book.lock();
    let matches = |g: &Goal| {
        (!any_id && g.info.goal_id == id)
            || (any_id && any_time)
            || (!any_time && g.info.stamp.to_nanos() <= stamp.to_nanos())
    };
    let error = shared.error_rad();
    let mut canceling = Vec::new();
    let mut terminated = false;
    for g in goals.iter_mut().filter(|g| matches(g)) {
        if g.ended() {
            terminated = true;
            continue;
        }
        offer(tx, Input::PointGoalEnd { token: g.token, restore: true }, "~/point_at", dropped);
        end(g, goal_status::CANCELED, error, "canceled: the command before the goal is back");
        canceling.push(g.info);
    }
    let return_code = match (canceling.is_empty(), terminated) {
        (false, _) => cancel_code::NONE,
        (true, true) => cancel_code::GOAL_TERMINATED,
        (true, false) if any_id => cancel_code::NONE,
        (true, false) => cancel_code::UNKNOWN_GOAL,
    };
    if !canceling.is_empty() {
        publish_status(&goals);
    }
    drop(goals);
    book.changed.notify_waiters();
    CancelGoalResponse { return_code, goals_canceling: canceling }
}

/// The result of goal `id` once it has ended (UNKNOWN at once for a goal
/// never seen, or forgotten).
async fn result_of(id: &Uuid, book: &Book) -> PointAtGetResultResponse {
    loop {
        // Registered before the look, so no change between is missed.
        let changed = book.changed.notified();
        {
            let goals = book.lock();
            match goals.iter().find(|g| g.info.goal_id == *id) {
                None => {
                    return PointAtGetResultResponse {
                        status: goal_status::UNKNOWN,
                        result: PointAtResult { final_error_rad: f64::NAN, message: "no such goal".into() },
                    };
                }
                Some(g) if g.ended() => return PointAtGetResultResponse { status: g.status, result: g.result.clone() },
                Some(_) => {}
            }
        }
        changed.await;
    }
}

/// One feedback period: the goal in force gets its feedback; one whose
/// command a setpoint replaced is aborted; one within its tolerance
/// succeeds.
fn feedback_step(
    writer: &DataWriter<PointAtFeedbackMessage, CDRSerializerAdapter<PointAtFeedbackMessage>>,
    tx: &Inbox,
    dropped: &AtomicU64,
    book: &Book,
    shared: &PointShared,
    publish_status: &impl Fn(&[Goal]),
) {
    let mut goals = book.lock();
    let (active, error) = (shared.active(), shared.error_rad());
    let mut changed = false;
    for g in goals.iter_mut().filter(|g| !g.ended()) {
        if g.token != active {
            // Tokens grow: a larger one in force is a newer goal (its
            // send_goal has not booked it yet).
            let why = if active > g.token {
                "ended: replaced by a newer goal"
            } else {
                "ended: replaced by a setpoint on a setpoint/* topic"
            };
            end(g, goal_status::ABORTED, error, why);
            changed = true;
            continue;
        }
        let Some(e) = error else { continue };
        let msg = PointAtFeedbackMessage { goal_id: g.info.goal_id, feedback: PointAtFeedback { error_rad: e } };
        if let Err(err) = writer.write(msg, None) {
            log::debug!("~/point_at: feedback not written: {err:?}");
        }
        if g.tolerance_rad > 0.0 && e <= g.tolerance_rad {
            offer(tx, Input::PointGoalEnd { token: g.token, restore: false }, "~/point_at", dropped);
            end(
                g,
                goal_status::SUCCEEDED,
                error,
                "succeeded: on target within tolerance_rad; the pointing stays in force",
            );
            changed = true;
        }
    }
    if changed {
        publish_status(&goals);
        drop(goals);
        book.changed.notify_waiters();
    }
}
