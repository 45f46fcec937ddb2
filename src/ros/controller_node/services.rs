//! The node's own services, `~/enable` and `~/reset`: each request becomes
//! an [`Input`] for the control thread; the reply says whether it was
//! queued.

use std::sync::Arc;
use std::sync::atomic::AtomicU64;

use futures::{StreamExt, pin_mut};
use tokio::task::JoinHandle;

use super::super::common::{NodeError, Startup, server};
use super::super::msgs::{SetBool, SetBoolResponse, Trigger as TriggerSrv, TriggerResponse};
use super::control::{Inbox, Input, offer};

type Server<S> = ros2_client::Server<
    <S as super::super::msgs::RosService>::Request,
    <S as super::super::msgs::RosService>::Response,
>;

/// `~/enable` and `~/reset`.
pub(super) struct Services {
    enable: Server<SetBool>,
    reset: Server<TriggerSrv>,
}

impl Services {
    /// Creates both servers.
    pub(super) fn create(node: &mut ros2_client::Node, st: &Startup) -> Result<Self, NodeError> {
        Ok(Self { enable: server::<SetBool>(node, st, "~/enable")?, reset: server::<TriggerSrv>(node, st, "~/reset")? })
    }

    /// One task per service.
    pub(super) fn spawn(
        self,
        rt: &tokio::runtime::Runtime,
        tx: &Inbox,
        dropped: &Arc<AtomicU64>,
    ) -> Vec<JoinHandle<()>> {
        let mut tasks = Vec::new();
        {
            let (tx, dropped, srv) = (tx.clone(), Arc::clone(dropped), self.enable);
            tasks.push(rt.spawn(async move {
                let reqs = srv.receive_request_stream();
                pin_mut!(reqs);
                while let Some(r) = reqs.next().await {
                    if let Ok((id, req)) = r {
                        let ok = offer(&tx, Input::Enable(req.data), "~/enable", &dropped);
                        let message = match (ok, req.data) {
                            (false, _) => "refused: control thread input queue full",
                            (true, true) => "enabled",
                            (true, false) => "disabled: zero effort, adaptation frozen",
                        };
                        let resp = SetBoolResponse { success: ok, message: message.into() };
                        if let Err(e) = srv.async_send_response(id, resp).await {
                            log::warn!("~/enable: response failed: {e:?}");
                        }
                        log::info!("~/enable({}): {message}", req.data);
                    }
                }
            }));
        }
        {
            let (tx, dropped, srv) = (tx.clone(), Arc::clone(dropped), self.reset);
            tasks.push(rt.spawn(async move {
                let reqs = srv.receive_request_stream();
                pin_mut!(reqs);
                while let Some(r) = reqs.next().await {
                    if let Ok((id, _)) = r {
                        let ok = offer(&tx, Input::Reset, "~/reset", &dropped);
                        let message = if ok {
                            "adaptive gains and integrators back to their initial values"
                        } else {
                            "refused: control thread input queue full"
                        };
                        let resp = TriggerResponse { success: ok, message: message.into() };
                        if let Err(e) = srv.async_send_response(id, resp).await {
                            log::warn!("~/reset: response failed: {e:?}");
                        }
                        log::info!("~/reset");
                    }
                }
            }));
        }
        tasks
    }
}
