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
    /// Requests refused unread: from a Cyclone DDS client without a related
    /// sample identity, so in rmw_cyclonedds's format (the call's header
    /// inside the body), which this server would read as the request itself.
    pub foreign: AtomicU64,
}

/// The counters of every server of this process (one node per process).
pub static STATS: ServiceStats = ServiceStats {
    replies: AtomicU64::new(0),
    unmatched: AtomicU64::new(0),
    waited: AtomicU64::new(0),
    foreign: AtomicU64::new(0),
};

/// Whether `writer` belongs to an Eclipse Cyclone DDS participant: its GUID
/// prefix starts with Cyclone's RTPS vendor id 01.10 (Cyclone, like Fast
/// DDS with 01.0f and RustDDS, puts its vendor id at the head of the prefix).
fn is_cyclone(writer: GUID) -> bool {
    writer.prefix.as_ref()[..2] == [0x01, 0x10]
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
    matched: Mutex<HashSet<GUID>>,
}

/// The DDS type names of service `pkg/Name`: `pkg::srv::dds_::Name_Request_`.
fn dds_type(package: &str, name: &str, part: &str) -> String {
    format!("{package}::srv::dds_::{name}_{part}_")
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
        let name: Name = st.service_name(written)?;
        let node_name: NodeName = st.ros_node_name()?;
        let qos: QosProfile = service_qos();
        let dds_qos: rustdds::QosPolicies = (&qos).into();
        let dp = ctx.domain_participant();
        let rq = dp
            .create_topic(
                name.to_dds_name("rq", &node_name, "Request"),
                dds_type(package, type_name, "Request"),
                &dds_qos,
                TopicKind::NoKey,
            )
            .map_err(mw)?;
        let rr = dp
            .create_topic(
                name.to_dds_name("rr", &node_name, "Reply"),
                dds_type(package, type_name, "Response"),
                &dds_qos,
                TopicKind::NoKey,
            )
            .map_err(mw)?;
        let requests = node.create_subscription::<Req>(&rq, Some(qos.clone())).map_err(mw)?;
        let publisher = dp.create_publisher(&dds_qos).map_err(mw)?;
        let replies =
            publisher.create_datawriter_no_key::<Resp, CDRSerializerAdapter<Resp>>(&rr, Some(dds_qos)).map_err(mw)?;
        Ok(Self { name: name.to_string(), requests, replies, matched: Mutex::new(HashSet::new()) })
    }

    /// The resolved service name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Takes the reply writer's match statuses into the matched set.
    fn drain_statuses(&self) {
        let mut set = match self.matched.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        while let Some(status) = self.replies.try_recv_status() {
            if let rustdds::DataWriterStatus::PublicationMatched { current, reader, .. } = status {
                if current.count_change() > 0 {
                    set.insert(reader);
                } else if current.count_change() < 0 {
                    set.remove(&reader);
                }
            }
        }
    }

    /// Whether the reply reader of `client` is matched: that reader itself
    /// when the client named a reader (rmw_fastrtps, rmw_cyclonedds), else
    /// a reader of the same participant (a RustDDS client names its request
    /// writer).
    fn is_matched(&self, client: GUID) -> bool {
        self.drain_statuses();
        let set = match self.matched.lock() {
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
    /// reply, which is sent once the client can receive it (see the module
    /// docs).
    pub async fn serve<F, Fut>(&self, mut handle: F)
    where
        F: FnMut(Req) -> Fut,
        Fut: std::future::Future<Output = Resp>,
    {
        let stream = self.requests.async_stream();
        pin_mut!(stream);
        while let Some(r) = stream.next().await {
            match r {
                Ok((req, info)) => {
                    let id = match info.related_request_id() {
                        Some(rid) => RequestId {
                            client: GUID::from(rid.writer_gid),
                            sequence_number: if rid.sequence_number == i64::from(SequenceNumber::UNKNOWN) {
                                info.sequence_number()
                            } else {
                                rid.sequence_number
                            },
                        },
                        None if is_cyclone(GUID::from(info.publisher_gid())) => {
                            // rmw_cyclonedds puts the call's 16-byte header
                            // (client GUID half, sequence number) inside the
                            // body and sends no related sample identity: the
                            // request type would decode the header as its
                            // fields (a Trigger would run, a SetBool would read
                            // a GUID byte as its data). Refused, not acted on;
                            // no reply (the client could not read ours).
                            let n = STATS.foreign.fetch_add(1, Ordering::Relaxed) + 1;
                            log::warn!(
                                "{}: request from {:?} refused: a Cyclone DDS client without a related sample \
                                 identity, so rmw_cyclonedds's request format, which this server does not speak \
                                 (it speaks rmw_fastrtps's); {n} such requests so far",
                                self.name,
                                GUID::from(info.publisher_gid())
                            );
                            continue;
                        }
                        // A RustDDS writer's repair of a request can come
                        // without its inline QoS: the request writer names
                        // the client.
                        None => RequestId {
                            client: GUID::from(info.publisher_gid()),
                            sequence_number: info.sequence_number(),
                        },
                    };
                    log::debug!("{}: request {} from {:?}", self.name, id.sequence_number, id.client);
                    let resp = handle(req).await;
                    self.reply(id, resp).await;
                }
                Err(e) => log::warn!("{}: request receive error {e:?}", self.name),
            }
        }
    }

    /// Sends `resp` to the client of `id`, after waiting up to
    /// [`MATCH_WAIT`] for its reply reader to be matched.
    pub async fn reply(&self, id: RequestId, resp: Resp) {
        let start = Instant::now();
        let mut waited = false;
        while !self.is_matched(id.client) {
            if start.elapsed() >= MATCH_WAIT {
                let n = STATS.unmatched.fetch_add(1, Ordering::Relaxed) + 1;
                log::warn!(
                    "{}: the reply reader of client {:?} is not matched after {} ms; replying anyway \
                     ({n} such replies so far)",
                    self.name,
                    id.client,
                    MATCH_WAIT.as_millis()
                );
                break;
            }
            waited = true;
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        STATS.waited.fetch_add(u64::from(waited), Ordering::Relaxed);
        log::debug!(
            "{}: reply {} to {:?} after {:.1} ms",
            self.name,
            id.sequence_number,
            id.client,
            start.elapsed().as_secs_f64() * 1e3
        );
        let opts = WriteOptionsBuilder::new()
            .source_timestamp(rustdds::Timestamp::now())
            .related_sample_identity(SampleIdentity {
                writer_guid: id.client,
                sequence_number: SequenceNumber::from(id.sequence_number),
            })
            .build();
        match self.replies.async_write_with_options(resp, opts).await {
            Ok(_) => {
                STATS.replies.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => log::warn!("{}: reply failed: {:?}", self.name, e.forget_data()),
        }
    }
}
