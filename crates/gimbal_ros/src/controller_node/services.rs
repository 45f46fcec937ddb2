//! The node's own services, `~/enable` and `~/reset`: each request becomes
//! an [`Input`] for the control thread; the reply says whether it was
//! queued.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use tokio::task::JoinHandle;

use crate::common::{NodeError, Startup};
use crate::controller_node::control::{Inbox, Input, offer};
use crate::msgs::{SetBool, SetBoolResponse, Trigger as TriggerSrv, TriggerResponse};
use crate::service::{Server, ServerOf};
use gimbal_core::edges::EnableRefused;

/// `~/enable` and `~/reset`.
pub(super) struct Services {
    enable: ServerOf<SetBool>,
    reset: ServerOf<TriggerSrv>,
}

impl Services {
    /// Creates both servers.
    pub(super) fn create(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
    ) -> Result<Self, NodeError> {
        Ok(Self {
            enable: Server::of::<SetBool>(node, ctx, st, "~/enable")?,
            reset: Server::of::<TriggerSrv>(node, ctx, st, "~/reset")?,
        })
    }

    /// One task per service.
    pub(super) fn spawn(
        self,
        rt: &tokio::runtime::Runtime,
        tx: &Inbox,
        dropped: &Arc<AtomicU64>,
        lifecycle_active: Option<Arc<AtomicBool>>,
    ) -> Vec<JoinHandle<()>> {
        let mut tasks = Vec::new();
        {
            let (tx, dropped, srv) = (tx.clone(), Arc::clone(dropped), self.enable);
            tasks.push(rt.spawn(async move {
                srv.serve(|req| {
                    let (tx, dropped, lifecycle_active) = (tx.clone(), Arc::clone(&dropped), lifecycle_active.clone());
                    async move {
                        // A managed node enables only through its lifecycle.
                        if req.data && lifecycle_active.as_ref().is_some_and(|a| !a.load(Ordering::SeqCst)) {
                            let message = "refused: the node is not active; activate it with ~/change_state";
                            log::info!("~/enable(true): {message}");
                            return SetBoolResponse { success: false, message: message.into() };
                        }
                        let (reply, answer) = futures::channel::oneshot::channel();
                        let queued = offer(&tx, Input::Enable(req.data, reply), "~/enable", &dropped);
                        // The runtime's refusal (stale inputs, calibration, a moving payload) passes through.
                        let refusal =
                            if queued { answer.await.unwrap_or(Err(EnableRefused::Stopped)).err() } else { None };
                        let ok = queued && refusal.is_none();
                        let message = match (queued, req.data, &refusal) {
                            (false, _, _) => "refused: control thread input queue full".to_owned(),
                            (true, _, Some(e)) => format!("refused: {e}"),
                            (true, true, None) => "enabled".to_owned(),
                            (true, false, None) => "disabled: zero effort, adaptation frozen".to_owned(),
                        };
                        log::info!("~/enable({}): {message}", req.data);
                        SetBoolResponse { success: ok, message }
                    }
                })
                .await;
            }));
        }
        {
            let (tx, dropped, srv) = (tx.clone(), Arc::clone(dropped), self.reset);
            tasks.push(rt.spawn(async move {
                srv.serve(|_| {
                    let ok = offer(&tx, Input::Reset, "~/reset", &dropped);
                    let message = if ok {
                        "adaptive gains and integrators back to their initial values"
                    } else {
                        "refused: control thread input queue full"
                    };
                    log::info!("~/reset");
                    std::future::ready(TriggerResponse { success: ok, message: message.into() })
                })
                .await;
            }));
        }
        tasks
    }
}
