//! The gRPC service: each call is validated into domain types by `gf-proto`, checked against the caller's
//! token identity, and handed to `Farm`. Spans per call carry the task, stage, attempt and worker.

// The tonic service trait returns `tonic::Status` (large) by design.
#![allow(clippy::result_large_err)]

use super::artifacts::StagedFile;
use super::core::Farm;
use super::status::{snapshot, TaskList};
use gf_proto::auth::identity;
use gf_proto::{pb, Error};
use gf_task::{ArtifactName, AttemptRef, Completion, FailReport, LeaseRequest, RequeueRequest, UploadHeader};
use std::pin::Pin;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio_stream::Stream;
use tonic::{Request, Response, Status, Streaming};
use tracing::{debug, debug_span, info_span, Instrument};

/// The `Farm` gRPC service of one run.
#[derive(Debug, Clone)]
pub struct FarmService {
    pub farm: Arc<Farm>,
    /// Largest artifact accepted, in bytes.
    pub max_artifact_bytes: u64,
}

fn task_span(method: &'static str, at: &AttemptRef, worker: &str) -> tracing::Span {
    info_span!("rpc", method, task = %at.task, stage = %at.task.stage, attempt = at.attempt.0, worker)
}

impl FarmService {
    async fn lease_inner(&self, req: LeaseRequest) -> Result<pb::LeaseResponse, Error> {
        let deadline = Instant::now() + Duration::from_millis(req.wait_ms as u64);
        loop {
            // Register for wake-ups before looking, so a task made ready in between is not missed.
            let notified = self.farm.wakeup.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            if let Some(t) = self.farm.try_lease(&req).await? {
                debug!(task = %t.at.task, attempt = t.at.attempt.0, "leased");
                return Ok(pb::LeaseResponse { task: Some((&t).into()), run_complete: false });
            }
            let complete = self.farm.is_complete();
            let now = Instant::now();
            if complete || now >= deadline {
                return Ok(pb::LeaseResponse { task: None, run_complete: complete });
            }
            // Backoffs end without a wake-up: look again at least every 250 ms.
            let wait = (deadline - now).min(Duration::from_millis(250));
            let _ = tokio::time::timeout(wait, notified).await;
        }
    }
}

type FetchStream = Pin<Box<dyn Stream<Item = Result<pb::FetchChunk, Status>> + Send>>;

#[tonic::async_trait]
impl pb::farm_server::Farm for FarmService {
    async fn lease(&self, request: Request<pb::LeaseRequest>) -> Result<Response<pb::LeaseResponse>, Status> {
        let id = identity(&request)?;
        let req = LeaseRequest::try_from(request.into_inner())?;
        id.allows(&req.worker)?;
        // Leases and heartbeats are the hot calls: their spans are at debug level (RUST_LOG=debug shows them).
        let span = debug_span!("rpc", method = "lease", worker = %req.worker);
        Ok(Response::new(self.lease_inner(req).instrument(span).await?))
    }

    async fn heartbeat(
        &self,
        request: Request<pb::HeartbeatRequest>,
    ) -> Result<Response<pb::HeartbeatResponse>, Status> {
        let id = identity(&request)?;
        let (at, worker): (AttemptRef, String) = request.into_inner().try_into()?;
        id.allows(&worker)?;
        let span = debug_span!("rpc", method = "heartbeat", task = %at.task, attempt = at.attempt.0, worker = %worker);
        let lease_ms = self.farm.heartbeat(&at, &worker).instrument(span).await?;
        Ok(Response::new(pb::HeartbeatResponse { lease_ms }))
    }

    async fn upload(
        &self,
        request: Request<Streaming<pb::UploadChunk>>,
    ) -> Result<Response<pb::UploadResponse>, Status> {
        let id = identity(&request)?;
        let mut stream = request.into_inner();
        let first = stream.message().await?.ok_or_else(|| Error::InvalidArgument("empty upload".into()))?;
        let header = match first.part {
            Some(pb::upload_chunk::Part::Header(h)) => UploadHeader::try_from(h)?,
            _ => return Err(Error::InvalidArgument("an upload starts with its header".into()).into()),
        };
        let span = task_span("upload", &header.at, "");
        async {
            self.farm.check_current(&header.at, id.worker())?;
            let mut file =
                StagedFile::create(&self.farm.paths, &header.at, &header.name, header.size, self.max_artifact_bytes)?;
            loop {
                let msg = match stream.message().await {
                    Ok(Some(m)) => m,
                    Ok(None) => break,
                    Err(s) => {
                        file.discard();
                        return Err(s);
                    }
                };
                let r = match msg.part {
                    Some(pb::upload_chunk::Part::Data(d)) => file.write(&d),
                    _ => Err(Error::InvalidArgument("a second header in one upload".into())),
                };
                if let Err(e) = r {
                    file.discard();
                    return Err(e.into());
                }
            }
            let (sha256, size) = file.finish()?;
            debug!(name = %header.name, size, "uploaded");
            Ok(Response::new(pb::UploadResponse {
                artifact: Some(pb::Artifact { name: header.name.to_string(), size, sha256: sha256.to_vec() }),
            }))
        }
        .instrument(span)
        .await
    }

    type FetchStream = FetchStream;

    async fn fetch(&self, request: Request<pb::FetchRequest>) -> Result<Response<FetchStream>, Status> {
        let id = identity(&request)?;
        let (at, name): (AttemptRef, ArtifactName) = request.into_inner().try_into()?;
        let path = self.farm.input_path(&at, &name, id.worker())?;
        let bytes = tokio::fs::read(&path).await.map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        let chunks: Vec<Result<pb::FetchChunk, Status>> = if bytes.is_empty() {
            vec![Ok(pb::FetchChunk { data: Vec::new() })]
        } else {
            bytes.chunks(gf_proto::CHUNK_BYTES).map(|c| Ok(pb::FetchChunk { data: c.to_vec() })).collect()
        };
        Ok(Response::new(Box::pin(tokio_stream::iter(chunks))))
    }

    async fn complete(&self, request: Request<pb::CompleteRequest>) -> Result<Response<pb::CompleteResponse>, Status> {
        let id = identity(&request)?;
        let c = Completion::try_from(request.into_inner())?;
        id.allows(&c.worker)?;
        let span = task_span("complete", &c.at, &c.worker);
        // Run the completion to its end even if the caller goes away meanwhile (its retry is then a duplicate):
        // a completion dropped half-way would leave the attempt marked as being completed.
        let farm = self.farm.clone();
        let duplicate = tokio::spawn(async move { farm.complete(c).await }.instrument(span.clone()))
            .await
            .map_err(|e| Error::Io(format!("completion task: {e}")))??;
        span.in_scope(|| debug!(duplicate, "completed"));
        Ok(Response::new(pb::CompleteResponse { duplicate }))
    }

    async fn complete_and_lease(
        &self,
        request: Request<pb::CompleteAndLeaseRequest>,
    ) -> Result<Response<pb::CompleteAndLeaseResponse>, Status> {
        let id = identity(&request)?;
        let (c, next): (Completion, LeaseRequest) = request.into_inner().try_into()?;
        id.allows(&c.worker)?;
        // The hot call of a busy farm: its span is at debug level, like Lease's.
        let span = debug_span!("rpc", method = "complete_and_lease", task = %c.at.task, attempt = c.at.attempt.0, worker = %c.worker);
        // As in Complete, the completion (and the lease queued with it) runs to its end even if the caller
        // goes away; a retry is then a duplicate and leases again.
        // Without files to land there is no wait before the state change (only after it, for the commit),
        // so a dropped call cannot stop half-way: no task of its own needed then.
        let (duplicate, task) = if c.artifacts.is_empty() {
            self.farm.complete_then_lease(c, Some(&next)).instrument(span.clone()).await?
        } else {
            let farm = self.farm.clone();
            let lease = next.clone();
            tokio::spawn(async move { farm.complete_then_lease(c, Some(&lease)).await }.instrument(span.clone()))
                .await
                .map_err(|e| Error::Io(format!("completion task: {e}")))??
        };
        let lease = match task {
            Some(t) => pb::LeaseResponse { task: Some((&t).into()), run_complete: false },
            // Nothing ready at once: wait as a Lease call would (none when the worker asked for no wait).
            None => self.lease_inner(next).instrument(span).await?,
        };
        Ok(Response::new(pb::CompleteAndLeaseResponse {
            complete: Some(pb::CompleteResponse { duplicate }),
            lease: Some(lease),
        }))
    }

    async fn fail(&self, request: Request<pb::FailRequest>) -> Result<Response<pb::FailResponse>, Status> {
        let id = identity(&request)?;
        let r = FailReport::try_from(request.into_inner())?;
        id.allows(&r.worker)?;
        let span = task_span("fail", &r.at, &r.worker);
        let (class, message) = (r.class.as_str(), r.message.clone());
        let dead = self.farm.fail(r).instrument(span.clone()).await?;
        span.in_scope(|| tracing::info!(class, error = %message, dead, "attempt failed"));
        Ok(Response::new(pb::FailResponse { dead }))
    }

    async fn requeue(&self, request: Request<pb::RequeueRequest>) -> Result<Response<pb::RequeueResponse>, Status> {
        let id = identity(&request)?;
        // An operator's call: a worker's own token may run tasks, not choose which run again.
        if let Some(w) = id.worker() {
            return Err(Error::PermissionDenied(format!("worker `{w}`'s token may not requeue tasks")).into());
        }
        let req = RequeueRequest::try_from(request.into_inner())?;
        let span = info_span!("rpc", method = "requeue", stage = %req.stage);
        let r = self.farm.requeue(&req).instrument(span).await?;
        Ok(Response::new(pb::RequeueResponse { garments: r.garments, downstream: r.downstream as u32 }))
    }

    async fn status(&self, request: Request<pb::StatusRequest>) -> Result<Response<pb::StatusResponse>, Status> {
        identity(&request)?;
        let list = if request.get_ref().tasks { TaskList::All } else { TaskList::Problems };
        let s = snapshot(&self.farm, list);
        Ok(Response::new((&s).into()))
    }
}
