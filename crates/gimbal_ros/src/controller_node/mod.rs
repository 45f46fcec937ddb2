//! `gimbal_controller`: the runtime of [`gimbal_runtime::controller`] on
//! ROS 2. [`run`] reads top to bottom as the node starts:
//!
//! 1. parameters: compiled-in defaults, `--params-file`, `-p`, validated
//!    by the table ([`start_node`]);
//! 2. endpoints: subscriptions (`endpoints.rs`), publishers
//!    (`publisher.rs`), services (`services.rs`);
//! 3. tasks on the tokio runtime: one per service (the six parameter
//!    services of [`ParamServer`] and ours, all replying only once the
//!    client can receive, [`crate::service`]), one per subscription, the
//!    1 Hz diagnostics (no ros2-client spinner: `/parameter_events` is
//!    ours too);
//! 4. threads: the control thread (`control.rs`) owns the
//!    [`ControllerRuntime`] and steps it (absolute-deadline timer, or once
//!    per complete sample); the publisher thread (`publisher.rs`) turns its
//!    outputs into messages.
//!
//! The control thread shares no lock with the DDS threads: inputs and
//! outputs cross bounded lock-free channels, and messages (which allocate)
//! are built and published off it.

mod control;
mod direct_io;
mod endpoints;
mod lifecycle;
pub mod params;
mod point_action;
mod publisher;
mod services;
pub mod vehicle_input;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64};

use crossbeam_channel::{TrySendError, bounded};

use crate::common::{
    NodeClock, NodeError, NodeStart, mw, node_options, node_runtime, shutdown, start_node, wait_for_shutdown_signal,
};
use crate::param_server::ParamServer;

use control::{Inbox, Input, Output};
use gimbal_core::params::as_bool;
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::Trigger;
use gimbal_runtime::realtime;
pub use params::ControllerNodeParams;
use rustdds::mio1;

/// Default node name.
pub const NODE_NAME: &str = "gimbal_controller";

/// Capacity of the input queue to the control thread and of its output
/// queue to the publisher thread.
const QUEUE: usize = 4096;

/// Runs the node until SIGINT/SIGTERM. `args` excludes `argv[0]`.
///
/// # Errors
/// [`NodeError`] for bad arguments, files, parameters or environment
/// (before any DDS traffic), or a middleware failure.
pub fn run(args: Vec<String>) -> Result<(), NodeError> {
    // 1. Parameters.
    let Some(NodeStart { st, params, use_sim_time, log_rx }) =
        start_node(args, NODE_NAME, ControllerNodeParams::default())?
    else {
        return Ok(());
    };
    let use_sim_time = match use_sim_time {
        Some(v) => as_bool("use_sim_time", &v)?,
        None => false,
    };
    let runtime = ControllerRuntime::new(params.runtime.clone())?;
    if params.lock_memory {
        match realtime::lock_memory() {
            Ok(()) => {
                let mib = realtime::prefault_heap(usize::try_from(params.prefault_heap_mib).unwrap_or(0));
                log::info!("memory locked (mlockall), {mib} MiB of heap pre-faulted");
            }
            Err(e) => log::warn!("realtime.lock_memory refused ({e}); memory not locked"),
        }
    }
    log::info!(
        "{}: {} ({} adaptation) at {} Hz, trigger {}, joints {:?}, domain {}, discovery {:?}",
        st.fqn(),
        params.runtime.control.kind,
        params.runtime.control.fsmc.adaptation,
        params.runtime.rate_hz,
        params.runtime.trigger,
        params.runtime.joints,
        st.env.domain_id,
        st.env.discovery
    );

    // 2. Endpoints.
    let tokio_rt = node_runtime()?;
    let ctx = st.context()?;
    let (in_tx, in_rx) = bounded::<Input>(QUEUE);
    // With `trigger: sample` the control thread waits on its IMU reader and
    // this poll's doorbell (rung by the inbox); on its timer it needs neither.
    let poll = if params.runtime.trigger == Trigger::Sample {
        Some(mio1::Poll::new().map_err(|e| NodeError::Runtime(format!("mio poll: {e}")))?)
    } else {
        None
    };
    let waker = match &poll {
        Some(p) => Some(Arc::new(
            mio1::Waker::new(p.registry(), direct_io::INBOX_TOKEN)
                .map_err(|e| NodeError::Runtime(format!("mio waker: {e}")))?,
        )),
        None => None,
    };
    let in_tx = Inbox::new(in_tx, waker);
    let dropped_inputs = Arc::new(AtomicU64::new(0));
    let mut node = ctx.new_node(st.ros_node_name()?, node_options()).map_err(mw)?;
    let clock = NodeClock::new(use_sim_time);
    let param_server = {
        let in_tx = in_tx.clone();
        ParamServer::new(
            &mut node,
            &ctx,
            &st,
            params.clone(),
            use_sim_time,
            Some(clock.clone()),
            // Never block a service task: a full queue refuses the set.
            Box::new(move |p| match in_tx.try_send(Input::Params(Box::new(p))) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(_)) => Err("control thread input queue full; try again".into()),
                Err(TrySendError::Disconnected(_)) => Err("control thread stopped".into()),
            }),
        )?
    };
    let readers = endpoints::Subscriptions::create(&mut node, &st, &params)?;
    let mut publishers = publisher::Publishers::create(&mut node, &st, &params)?;
    // The control thread serves every subscription and the effort itself.
    let effort = publishers.take_effort().ok_or_else(|| NodeError::Runtime("effort publisher already taken".into()))?;
    let diag_pub = crate::common::publisher(&mut node, &st, "/diagnostics", &crate::common::qos(params.command_qos()))?;
    let services = services::Services::create(&mut node, &ctx, &st)?;
    let point_action = point_action::PointAction::create(&mut node, &ctx, &st)?;
    let point_shared = point_action::PointShared::new();
    let managed = if params.lifecycle { Some(lifecycle::LifecycleNode::create(&mut node, &ctx, &st)?) } else { None };
    if managed.is_some() {
        // Unconfigured: no effort until activated (queued before any other input).
        let (reply, _) = futures::channel::oneshot::channel();
        let _ = in_tx.try_send(Input::Enable(false, reply));
    }

    // 3. Tasks.
    let _guard = tokio_rt.enter();
    let mut tasks = param_server.spawn(&tokio_rt, &mut node, &ctx, &st)?;
    // The tasks hold it now; it must be gone before the context (shutdown).
    drop(param_server);
    let logging = node.logging_handle();
    if let Some(rx) = log_rx {
        tasks.push(tokio_rt.spawn(crate::common::forward_rosout(logging, rx)));
    }
    let active = managed.as_ref().map(|m| Arc::clone(&m.active));
    tasks.extend(services.spawn(&tokio_rt, &in_tx, &dropped_inputs, active));
    tasks.extend(point_action.spawn(&tokio_rt, &in_tx, &dropped_inputs, Arc::clone(&point_shared), clock.clone()));
    if let Some(m) = managed {
        tasks.extend(m.spawn(&tokio_rt, &in_tx, &dropped_inputs));
    }
    let (snap_tx, snap_rx) = bounded(publisher::SNAPSHOT_QUEUE);
    let name = format!("{}: control", st.node_name);
    tasks.push(publisher::spawn_diagnostics(&tokio_rt, diag_pub, snap_rx, clock.clone(), name, params.runtime.rate_hz));

    // 4. Threads.
    let (out_tx, out_rx) = bounded::<Output>(QUEUE);
    let eager = Arc::new(AtomicBool::new(true));
    let effort_failures = Arc::new(AtomicU64::new(0));
    // Shared with the threads that look subscriber counts up; back to
    // one owner once they are joined.
    let node = Arc::new(node);
    let publisher = publisher::spawn(
        out_rx,
        publishers,
        &params,
        snap_tx,
        Arc::clone(&node),
        Arc::clone(&eager),
        Arc::clone(&effort_failures),
    )?;
    let io = direct_io::DirectIo {
        readers,
        effort,
        joints: params.runtime.joints.clone(),
        poll,
        effort_failures,
        publisher: Some((publisher.thread().clone(), eager)),
    };
    let control = {
        let clock = clock.clone();
        let node_params = params.clone();
        std::thread::Builder::new()
            .name("control".into())
            .spawn(move || {
                control::control_loop(
                    runtime,
                    &node_params,
                    &in_rx,
                    &out_tx,
                    &clock,
                    &dropped_inputs,
                    Some(io),
                    point_shared,
                );
            })
            .map_err(|e| NodeError::Runtime(e.to_string()))?
    };

    wait_for_shutdown_signal(&tokio_rt);
    log::info!("{}: shutting down", st.fqn());
    in_tx.send(Input::Stop);
    let _ = control.join();
    let _ = publisher.join();
    match Arc::try_unwrap(node) {
        Ok(node) => shutdown(&tokio_rt, tasks, node, ctx),
        Err(_) => log::warn!("node still shared at shutdown; leaving its endpoints to the process exit"),
    }
    Ok(())
}

/// The real control thread (`control_loop` with its input handling and
/// output hand-off) on a thread of its own, driven through its channels:
/// what `tests/no_alloc.rs` counts allocations on. Not part of the API.
#[doc(hidden)]
pub mod test_support {
    use super::control::{Input, Output};
    use super::{Arc, AtomicU64, ControllerNodeParams, ControllerRuntime, NodeClock, bounded};
    use crossbeam_channel::{Receiver, Sender};
    use std::thread::JoinHandle;
    use std::time::Duration;

    /// A running control thread.
    pub struct ControlThread {
        tx: Sender<Input>,
        rx: Receiver<Output>,
        thread: Option<JoinHandle<()>>,
    }

    impl ControlThread {
        /// Starts `control_loop` for `params` on the wall clock; `on_start`
        /// runs first on that thread. Output queue of `output_capacity`.
        ///
        /// # Errors
        /// The parameters' validation error.
        pub fn spawn(
            params: ControllerNodeParams,
            output_capacity: usize,
            on_start: fn(),
        ) -> Result<Self, gimbal_core::params::ParamError> {
            let rt = ControllerRuntime::new(params.runtime.clone())?;
            let (tx, in_rx) = bounded::<Input>(4096);
            let (out_tx, rx) = bounded::<Output>(output_capacity);
            let thread = std::thread::spawn(move || {
                on_start();
                super::control::control_loop(
                    rt,
                    &params,
                    &in_rx,
                    &out_tx,
                    &NodeClock::new(false),
                    &Arc::new(AtomicU64::new(0)),
                    None,
                    super::point_action::PointShared::new(),
                );
            });
            Ok(Self { tx, rx, thread: Some(thread) })
        }

        /// An IMU sample (rate x, y, z in rad/s), received at `rx_ns`.
        pub fn imu(&self, stamp_ns: i64, rate: [f64; 3], rx_ns: i64) {
            let extras = gimbal_runtime::controller::ImuExtras::default();
            let _ = self.tx.send(Input::Imu { stamp_ns, rate, extras, rx_ns });
        }

        /// A joint state in `joints` order, rad and rad/s.
        pub fn joints(&self, stamp_ns: i64, pos: [f64; 3], vel: [f64; 3], rx_ns: i64) {
            let _ = self.tx.send(Input::Joints { stamp_ns, pos, vel, velocity_given: true, rx_ns });
        }

        /// A rate setpoint (x, y, z), rad/s.
        pub fn rate_setpoint(&self, stamp_ns: i64, v: [f64; 3], rx_ns: i64) {
            let _ = self.tx.send(Input::RateSetpoint { stamp_ns, v, rx_ns });
        }

        /// The next output's (stamp ns, effort N·m, dropped outputs so far).
        #[must_use]
        pub fn next_output(&self, timeout: Duration) -> Option<(i64, [f64; 3], u64)> {
            self.rx.recv_timeout(timeout).ok().map(|o| (o.out.stamp_ns, o.out.effort_nm, o.dropped_outputs))
        }
    }

    impl Drop for ControlThread {
        fn drop(&mut self) {
            let _ = self.tx.send(Input::Stop);
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }
}
