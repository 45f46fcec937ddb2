//! A service server that does not lose replies.
//!
//! ros2-client's `Server` writes a reply as soon as the request is taken.
//! A client created a moment before its call (in a node that has been
//! running for a while, so `wait_for_service` returns at once) may not yet
//! have its reply reader matched by our reply writer: the reply goes to
//! nobody and the call hangs. rmw_fastrtps therefore waits, before it
//! replies, until that client's reply reader is matched, bounded by the
//! writer's blocking time. This server does the same:
//!
//! - requests arrive on a ros2-client `Subscription` (so the node's graph
//!   shows the service), with the request's related sample identity: for
//!   rmw_fastrtps and rmw_cyclonedds clients its writer GUID is the
//!   client's reply reader; for a RustDDS client it is the request writer,
//!   whose participant also holds the reply reader;
//! - replies go out on a RustDDS `DataWriter` whose `PublicationMatched`
//!   statuses give the set of matched reply readers;
//! - before each reply the server waits (up to [`MATCH_WAIT`]) until the
//!   client's reader is matched (exactly that reader, or for a RustDDS
//!   client any reader of the requesting participant); if it never
//!   appears, the reply is sent anyway, logged, and counted
//!   ([`ServiceStats::unmatched`]).
//!
//! It answers both request formats ROS 2 uses on DDS:
//!
//! - rmw_fastrtps's (and RustDDS's): the body is the request, the call is
//!   named by the related sample identity in the inline QoS, and so is the
//!   reply;
//! - rmw_cyclonedds's: a 16-byte header inside the body (the client's id,
//!   a `uint64`, and the call's sequence number, an `int64`), then the
//!   request, 8-aligned; no related sample identity. The reply carries the
//!   same header before the response.
//!
//! A request cannot tell its format by its bytes, only by its sender, so
//! each server has a reader and a writer per format on the same topics. A
//! request without a related sample identity from a Cyclone DDS participant
//! (GUID prefix `01 10`) is taken in Cyclone's format; every other request in
//! rmw_fastrtps's. The other format's reader drops it (it may not decode
//! there at all). Both reply writers reach every client; each client keeps
//! only its own reply (rmw_fastrtps by the related sample identity, which
//! the Cyclone-format reply does not carry; rmw_cyclonedds by the header,
//! which ours does not carry: the first 16 bytes of our reply are a
//! response's fields, which would have to equal the client's id and call).
//!
//! Everything is built from the public APIs of ros2-client (`Subscription`,
//! `Name::to_dds_name`, `Context::domain_participant`) and RustDDS
//! (`DataWriter::write_with_options`, `try_recv_status`).

use std::collections::HashSet;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use futures::{StreamExt, pin_mut};
use ros2_client::{Name, NodeName, QosProfile};
use rustdds::no_key::DataWriter;
use rustdds::serialization::CDRSerializerAdapter;
use rustdds::{GUID, SampleIdentity, SequenceNumber, StatusEvented, TopicKind, WriteOptionsBuilder};
use serde::{Deserialize, Serialize};

use crate::common::{NodeError, Startup, mw, service_qos};
use crate::msgs::RosService;

/// How long a reply waits for the client's reply reader to be matched
/// (rmw_fastrtps bounds the same wait by the writer's max blocking time,
/// 100 ms by default).
pub const MATCH_WAIT: Duration = Duration::from_millis(150);

/// Counters of the process's servers, for diagnostics.
#[derive(Debug)]
pub struct ServiceStats {
    /// Requests answered.
    pub replies: AtomicU64,
    /// Replies sent although the client's reply reader was not matched
    /// within [`MATCH_WAIT`] (the client may never see them).
    pub unmatched: AtomicU64,
    /// Replies that had to wait for the match.
    pub waited: AtomicU64,
    /// Requests taken in rmw_cyclonedds's format (from a Cyclone DDS client
    /// without a related sample identity) and answered in it.
    pub cyclone: AtomicU64,
    /// Requests that did not decode in one of the two formats (each request
    /// is read in both; see [`Server::serve`]).
    pub undecodable: AtomicU64,
}

/// The counters of every server of this process (one node per process).
pub static STATS: ServiceStats = ServiceStats {
    replies: AtomicU64::new(0),
    unmatched: AtomicU64::new(0),
    waited: AtomicU64::new(0),
    cyclone: AtomicU64::new(0),
    undecodable: AtomicU64::new(0),
};

/// Whether `writer` belongs to an Eclipse Cyclone DDS participant: its GUID
/// prefix starts with Cyclone's RTPS vendor id 01.10 (Cyclone, like Fast
/// DDS with 01.0f and RustDDS, puts its vendor id at the head of the prefix).
fn is_cyclone(writer: GUID) -> bool {
    writer.prefix.as_ref()[..2] == [0x01, 0x10]
}

/// rmw_cyclonedds's call header, at the head of a request's and a reply's
/// body (`cdds_request_header_t` in `rmw_cyclonedds_cpp/src/serdata.hpp`).
/// The server copies it into the reply unchanged; the client keeps the
/// replies that carry its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CycloneHeader {
    /// The client's id: its request writer's instance handle
    /// (`rmw_send_request`: `header.guid = info->client.pub->pubiid`).
    pub guid: u64,
    /// The call's sequence number.
    pub seq: i64,
}

/// A request or reply in rmw_cyclonedds's format: the header, then the body
/// (8-aligned, as the 16-byte header leaves it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycloneWrapped<M> {
    /// Which call.
    pub header: CycloneHeader,
    /// The request or the response.
    pub body: M,
}

impl<M: ros2_client::Message> ros2_client::Message for CycloneWrapped<M> {}

/// Who asked, and in which format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Caller {
    /// rmw_fastrtps's format: the reply names the call by its related sample
    /// identity.
    Fast(RequestId),
    /// rmw_cyclonedds's format: the reply carries the request's header;
    /// `client` is the request writer (whose participant holds the reply
    /// reader).
    Cyclone {
        /// The request writer.
        client: GUID,
        /// The header to copy into the reply.
        header: CycloneHeader,
    },
}

/// Who asked: the request's related sample identity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RequestId {
    /// The client's GUID as it gave it (reply reader, or request writer).
    pub client: GUID,
    /// The request's sequence number.
    pub sequence_number: i64,
}

/// A server with request type `Req` and response type `Resp`.
pub struct Server<Req, Resp: serde::Serialize> {
    name: String,
    requests: ros2_client::Subscription<Req>,
    replies: DataWriter<Resp, CDRSerializerAdapter<Resp>>,
    /// The rmw_cyclonedds-format reader and reply writer; none in a secured
    /// domain (no Cyclone DDS peer can join one here, and RustDDS's crypto
    /// plugin cannot key one local endpoint to two endpoints of the same
    /// remote participant, which the pair of formats would ask of every client).
    cyclone: Option<CycloneEndpoints<Req, Resp>>,
    /// The reply readers matched by `replies` and by `cyclone`'s.
    matched: [Mutex<HashSet<GUID>>; 2],
}

/// The second, rmw_cyclonedds-format reader and reply writer of a [`Server`].
struct CycloneEndpoints<Req, Resp: serde::Serialize> {
    requests: ros2_client::Subscription<CycloneWrapped<Req>>,
    replies: DataWriter<CycloneWrapped<Resp>, CDRSerializerAdapter<CycloneWrapped<Resp>>>,
}

/// The DDS type names of service `pkg/Name`: `pkg::srv::dds_::Name_Request_`.
fn dds_type(package: &str, name: &str, part: &str) -> String {
    format!("{package}::srv::dds_::{name}_{part}_")
}

/// A request as one of the two readers took it.
enum Incoming<Req> {
    Fast(ros2_client::ReadResult<(Req, ros2_client::MessageInfo)>),
    Cyclone(ros2_client::ReadResult<(CycloneWrapped<Req>, ros2_client::MessageInfo)>),
}

/// The server of service type `S` (one of ours in [`crate::msgs`]).
pub type ServerOf<S> = Server<<S as RosService>::Request, <S as RosService>::Response>;

impl<Req, Resp> Server<Req, Resp>
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    /// A server of service type `S` at `written`, see [`Server::new`].
    ///
    /// # Errors
    /// As [`Server::new`].
    pub fn of<S: RosService<Request = Req, Response = Resp>>(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
        written: &str,
    ) -> Result<Self, NodeError> {
        Self::new(node, ctx, st, written, S::PACKAGE, S::NAME)
    }

    /// A server of service type `package/srv/name` at `written` (e.g.
    /// `~/reset`), resolved and remapped like every other name, with the
    /// services' QoS (reliable, keep last 10).
    ///
    /// # Errors
    /// [`NodeError`] for a bad name or a middleware failure.
    pub fn new(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
        written: &str,
        package: &str,
        type_name: &str,
    ) -> Result<Self, NodeError> {
        Self::with_types(
            node,
            ctx,
            st,
            written,
            &dds_type(package, type_name, "Request"),
            &dds_type(package, type_name, "Response"),
        )
    }

    /// A server at `written` whose request and response have the DDS type
    /// names given (an action's services: `pkg::action::dds_::Name_SendGoal_Request_`).
    ///
    /// # Errors
    /// As [`Server::new`].
    pub fn with_types(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
        written: &str,
        request_type: &str,
        response_type: &str,
    ) -> Result<Self, NodeError> {
        let name: Name = st.service_name(written)?;
        let node_name: NodeName = st.ros_node_name()?;
        let qos: QosProfile = service_qos();
        let dds_qos: rustdds::QosPolicies = (&qos).into();
        let dp = ctx.domain_participant();
        let rq = dp
            .create_topic(
                name.to_dds_name("rq", &node_name, "Request"),
                request_type.to_owned(),
                &dds_qos,
                TopicKind::NoKey,
            )
            .map_err(mw)?;
        let rr = dp
            .create_topic(
                name.to_dds_name("rr", &node_name, "Reply"),
                response_type.to_owned(),
                &dds_qos,
                TopicKind::NoKey,
            )
            .map_err(mw)?;
        let requests = node.create_subscription::<Req>(&rq, Some(qos.clone())).map_err(mw)?;
        let publisher = dp.create_publisher(&dds_qos).map_err(mw)?;
        let replies = publisher
            .create_datawriter_no_key::<Resp, CDRSerializerAdapter<Resp>>(&rr, Some(dds_qos.clone()))
            .map_err(mw)?;
        let cyclone = if crate::security::secured() {
            None
        } else {
            Some(CycloneEndpoints {
                requests: node.create_subscription::<CycloneWrapped<Req>>(&rq, Some(qos.clone())).map_err(mw)?,
                replies: publisher
                    .create_datawriter_no_key::<CycloneWrapped<Resp>, CDRSerializerAdapter<CycloneWrapped<Resp>>>(
                        &rr,
                        Some(dds_qos),
                    )
                    .map_err(mw)?,
            })
        };
        Ok(Self {
            name: name.to_string(),
            requests,
            replies,
            cyclone,
            matched: [Mutex::new(HashSet::new()), Mutex::new(HashSet::new())],
        })
    }

    /// The resolved service name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Takes the reply writers' match statuses into the matched sets.
    fn drain_statuses(&self) {
        fn drain(set: &Mutex<HashSet<GUID>>, mut next: impl FnMut() -> Option<rustdds::DataWriterStatus>) {
            let mut set = match set.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            while let Some(status) = next() {
                if let rustdds::DataWriterStatus::PublicationMatched { current, reader, .. } = status {
                    if current.count_change() > 0 {
                        set.insert(reader);
                    } else if current.count_change() < 0 {
                        set.remove(&reader);
                    }
                }
            }
        }
        drain(&self.matched[0], || self.replies.try_recv_status());
        if let Some(c) = &self.cyclone {
            drain(&self.matched[1], || c.replies.try_recv_status());
        }
    }

    /// Whether the reply reader of `client` is matched by the writer of its
    /// format: that reader itself when the client named a reader
    /// (rmw_fastrtps), else a reader of the same participant (a RustDDS
    /// client names its request writer, and so does a Cyclone one).
    fn is_matched(&self, caller: &Caller) -> bool {
        self.drain_statuses();
        let (set, client) = match caller {
            Caller::Fast(id) => (&self.matched[0], id.client),
            Caller::Cyclone { client, .. } => (&self.matched[1], *client),
        };
        let set = match set.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        if client.entity_id.entity_kind.is_reader() {
            set.contains(&client)
        } else {
            set.iter().any(|r| r.prefix == client.prefix)
        }
    }

    /// Serves requests until the node goes away: `handle` computes each
    /// reply, which is sent once the client can receive it, in the client's
    /// format (see the module docs).
    ///
    /// A request that does not decode in one of the formats is counted
    /// ([`ServiceStats::undecodable`]) and logged at debug level with the
    /// error. It is not a WARN: every request reaches both readers, a
    /// well-formed request in one format may fail to decode in the other,
    /// and the error does not name the sender. One that decodes in neither
    /// is not answered (it names no call): its client times out, as with
    /// rmw_fastrtps.
    pub async fn serve<F, Fut>(&self, mut handle: F)
    where
        F: FnMut(Req) -> Fut,
        Fut: std::future::Future<Output = Resp>,
    {
        let stream = self.requests_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let Some((caller, req)) = self.taken(item) else { continue };
            let resp = handle(req).await;
            self.reply(caller, resp).await;
        }
    }

    /// [`Server::serve`] with the replies computed concurrently: a request
    /// whose reply waits (an action's result, sent when its goal ends)
    /// does not hold up the requests after it.
    pub async fn serve_concurrently<F, Fut>(&self, mut handle: F)
    where
        F: FnMut(Req) -> Fut,
        Fut: std::future::Future<Output = Resp>,
    {
        let stream = self.requests_stream().fuse();
        pin_mut!(stream);
        let mut pending = futures::stream::FuturesUnordered::new();
        loop {
            futures::select! {
                item = stream.next() => match item {
                    Some(item) => {
                        if let Some((caller, req)) = self.taken(item) {
                            let fut = handle(req);
                            pending.push(async move { (caller, fut.await) });
                        }
                    }
                    None => break,
                },
                done = pending.select_next_some() => {
                    let (caller, resp) = done;
                    self.reply(caller, resp).await;
                }
            }
        }
    }

    /// Both formats' requests, as they come.
    fn requests_stream(&self) -> impl futures::Stream<Item = Incoming<Req>> + '_ {
        let fast = self.requests.async_stream().map(Incoming::Fast);
        // Empty without the Cyclone endpoints; `select` goes on with `fast`.
        let cyclone =
            futures::stream::iter(self.cyclone.as_ref()).flat_map(|c| c.requests.async_stream()).map(Incoming::Cyclone);
        futures::stream::select(fast, cyclone)
    }

    /// The caller and request of one incoming sample, or None when it is
    /// the other format's or does not decode (see [`Server::serve`]).
    fn taken(&self, item: Incoming<Req>) -> Option<(Caller, Req)> {
        let taken = match item {
            Incoming::Fast(Ok((req, info))) => {
                let writer = GUID::from(info.publisher_gid());
                match info.related_request_id() {
                    Some(rid) => (
                        Caller::Fast(RequestId {
                            client: GUID::from(rid.writer_gid),
                            sequence_number: if rid.sequence_number == i64::from(SequenceNumber::UNKNOWN) {
                                info.sequence_number()
                            } else {
                                rid.sequence_number
                            },
                        }),
                        req,
                    ),
                    // rmw_cyclonedds's format: the other reader has it.
                    None if is_cyclone(writer) => return None,
                    // A RustDDS writer's repair of a request can come
                    // without its inline QoS: the request writer names
                    // the client.
                    None => (Caller::Fast(RequestId { client: writer, sequence_number: info.sequence_number() }), req),
                }
            }
            Incoming::Cyclone(Ok((wrapped, info))) => {
                let writer = GUID::from(info.publisher_gid());
                if info.related_request_id().is_some() || !is_cyclone(writer) {
                    return None;
                }
                STATS.cyclone.fetch_add(1, Ordering::Relaxed);
                (Caller::Cyclone { client: writer, header: wrapped.header }, wrapped.body)
            }
            // Each request arrives at both readers, and a well-formed
            // request in one format may not decode in the other: an
            // error names no sender, so it is no WARN (see above).
            Incoming::Fast(Err(e)) | Incoming::Cyclone(Err(e)) => {
                STATS.undecodable.fetch_add(1, Ordering::Relaxed);
                log::debug!("{}: a request that does not decode in one of the formats: {e:?}", self.name);
                return None;
            }
        };
        log::debug!("{}: request from {:?}", self.name, taken.0);
        Some(taken)
    }

    /// Sends `resp` to `caller` in its format, after waiting up to
    /// [`MATCH_WAIT`] for its reply reader to be matched.
    pub async fn reply(&self, caller: Caller, resp: Resp) {
        let start = Instant::now();
        let mut waited = false;
        while !self.is_matched(&caller) {
            if start.elapsed() >= MATCH_WAIT {
                let n = STATS.unmatched.fetch_add(1, Ordering::Relaxed) + 1;
                log::warn!(
                    "{}: the reply reader of {:?} is not matched after {} ms; replying anyway \
                     ({n} such replies so far)",
                    self.name,
                    caller,
                    MATCH_WAIT.as_millis()
                );
                break;
            }
            waited = true;
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        STATS.waited.fetch_add(u64::from(waited), Ordering::Relaxed);
        log::debug!("{}: reply to {:?} after {:.1} ms", self.name, caller, start.elapsed().as_secs_f64() * 1e3);
        let sent = match caller {
            Caller::Fast(id) => {
                let opts = WriteOptionsBuilder::new()
                    .source_timestamp(rustdds::Timestamp::now())
                    .related_sample_identity(SampleIdentity {
                        writer_guid: id.client,
                        sequence_number: SequenceNumber::from(id.sequence_number),
                    })
                    .build();
                self.replies
                    .async_write_with_options(resp, opts)
                    .await
                    .map(|_| ())
                    .map_err(|e| format!("{:?}", e.forget_data()))
            }
            Caller::Cyclone { header, .. } => {
                let opts = WriteOptionsBuilder::new().source_timestamp(rustdds::Timestamp::now()).build();
                match &self.cyclone {
                    Some(c) => c
                        .replies
                        .async_write_with_options(CycloneWrapped { header, body: resp }, opts)
                        .await
                        .map(|_| ())
                        .map_err(|e| format!("{:?}", e.forget_data())),
                    None => Err("no rmw_cyclonedds-format endpoints in a secured domain".to_owned()),
                }
            }
        };
        match sent {
            Ok(()) => {
                STATS.replies.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => log::warn!("{}: reply failed: {e}", self.name),
        }
    }
}

/// Calls `client`'s service with `req` and waits for its reply, skipping
/// replies for other clients that ros2-client cannot decode.
///
/// ros2-client's `async_call_service` fails at the first reply it cannot
/// read. Every server's replies reach every client of the service, and a
/// server that answers rmw_cyclonedds clients too (ours, see the module
/// docs) sends them replies without a related sample identity, which an
/// rmw_fastrtps-format client cannot decode: they are someone else's and
/// are skipped here, as rmw_fastrtps skips them. Any other error ends the
/// call.
///
/// # Errors
/// The request could not be written, or the reply reader failed.
pub async fn call_service<Req, Resp>(
    client: &ros2_client::Client<Req, Resp>,
    req: Req,
) -> Result<Resp, ros2_client::service::CallServiceError<()>>
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    let id = client.async_send_request(req).await?;
    loop {
        match client.async_receive_response(id).await {
            Ok(r) => return Ok(r),
            Err(ros2_client::error::ReadError::Deserialization { reason }) => {
                log::debug!("a reply for another client (or in another format) skipped: {reason}");
            }
            Err(e) => return Err(e.into()),
        }
    }
}
