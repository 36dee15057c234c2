//! Validation at the boundary: `TryFrom<pb::X>` into `gf-task` domain types (every field checked, errors
//! name the field), and the plain conversions back that clients use to build requests.

use crate::{pb, Error};
use gf_task::{
    check_component, ArtifactEntry, ArtifactName, Attempt, AttemptRef, Completion, FailReport, FailureClass,
    LeaseRequest, LeasedTask, RequeueRequest, RequeueSelect, Stage, StageStats, TaskId, UploadHeader,
};

/// Longest failure message kept, in bytes.
pub const MAX_FAIL_MESSAGE: usize = 8 * 1024;
/// Longest stats JSON accepted, in bytes.
pub const MAX_STATS_JSON: usize = 64 * 1024;
/// Most artifacts in one completion.
pub const MAX_ARTIFACTS: usize = 16;
/// Longest long-poll wait the coordinator grants, in milliseconds.
pub const MAX_WAIT_MS: u32 = 30_000;

fn invalid(field: &str, msg: impl std::fmt::Display) -> Error {
    Error::InvalidArgument(format!("{field}: {msg}"))
}

fn worker_id(field: &str, w: String) -> Result<String, Error> {
    check_component(&w).map_err(|e| invalid(field, e))?;
    Ok(w)
}

fn stage(field: &str, s: &str) -> Result<Stage, Error> {
    s.parse::<Stage>().map_err(|e| invalid(field, e))
}

impl TryFrom<pb::TaskRef> for AttemptRef {
    type Error = Error;
    fn try_from(t: pb::TaskRef) -> Result<Self, Error> {
        check_component(&t.garment).map_err(|e| invalid("task.garment", e))?;
        let stage = stage("task.stage", &t.stage)?;
        if t.attempt == 0 {
            return Err(invalid("task.attempt", "attempts count from 1"));
        }
        Ok(AttemptRef { task: TaskId::new(t.garment, stage), attempt: Attempt(t.attempt) })
    }
}

fn task_ref(t: Option<pb::TaskRef>) -> Result<AttemptRef, Error> {
    t.ok_or_else(|| invalid("task", "missing"))?.try_into()
}

impl TryFrom<pb::LeaseRequest> for LeaseRequest {
    type Error = Error;
    fn try_from(r: pb::LeaseRequest) -> Result<Self, Error> {
        let worker = worker_id("worker_id", r.worker_id)?;
        let mut stages = Vec::new();
        for (i, s) in r.stages.iter().enumerate() {
            let st = stage(&format!("stages[{i}]"), s)?;
            if !st.is_leased() {
                return Err(invalid(&format!("stages[{i}]"), format!("stage `{st}` runs in the coordinator")));
            }
            if !stages.contains(&st) {
                stages.push(st);
            }
        }
        if stages.is_empty() {
            return Err(invalid("stages", "no stage named"));
        }
        Ok(LeaseRequest { worker, stages, wait_ms: r.wait_ms.min(MAX_WAIT_MS) })
    }
}

impl TryFrom<pb::Artifact> for ArtifactEntry {
    type Error = Error;
    fn try_from(a: pb::Artifact) -> Result<Self, Error> {
        let name = ArtifactName::new(a.name).map_err(|e| invalid("artifact.name", e))?;
        let sha256: [u8; 32] =
            a.sha256.as_slice().try_into().map_err(|_| invalid("artifact.sha256", "expected 32 bytes"))?;
        Ok(ArtifactEntry { name, size: a.size, sha256 })
    }
}

impl TryFrom<pb::CompleteRequest> for Completion {
    type Error = Error;
    fn try_from(r: pb::CompleteRequest) -> Result<Self, Error> {
        let at = task_ref(r.task)?;
        let worker = worker_id("worker_id", r.worker_id)?;
        if r.artifacts.len() > MAX_ARTIFACTS {
            return Err(invalid("artifacts", format!("more than {MAX_ARTIFACTS}")));
        }
        let mut artifacts = Vec::with_capacity(r.artifacts.len());
        for (i, a) in r.artifacts.into_iter().enumerate() {
            let e = ArtifactEntry::try_from(a).map_err(|e| prefix(&format!("artifacts[{i}]"), e))?;
            ArtifactName::for_stage(e.name.as_str(), at.task.stage, &at.task.garment)
                .map_err(|err| invalid(&format!("artifacts[{i}].name"), err))?;
            if artifacts.iter().any(|x: &ArtifactEntry| x.name == e.name) {
                return Err(invalid(&format!("artifacts[{i}].name"), format!("`{}` listed twice", e.name)));
            }
            artifacts.push(e);
        }
        if r.stats_json.len() > MAX_STATS_JSON {
            return Err(invalid("stats_json", format!("longer than {MAX_STATS_JSON} bytes")));
        }
        let stats = StageStats::from_json(&r.stats_json).map_err(|e| invalid("stats_json", e))?;
        Ok(Completion { at, worker, artifacts, stats })
    }
}

/// A completion and the next lease, for one worker: both parts checked as on their own, and the worker ids
/// must agree (the lease is taken for the worker whose attempt is delivered).
impl TryFrom<pb::CompleteAndLeaseRequest> for (Completion, LeaseRequest) {
    type Error = Error;
    fn try_from(r: pb::CompleteAndLeaseRequest) -> Result<Self, Error> {
        let c = r.complete.ok_or_else(|| invalid("complete", "missing"))?;
        let c = Completion::try_from(c).map_err(|e| prefix("complete", e))?;
        let l = r.lease.ok_or_else(|| invalid("lease", "missing"))?;
        let l = LeaseRequest::try_from(l).map_err(|e| prefix("lease", e))?;
        if l.worker != c.worker {
            return Err(invalid(
                "lease.worker_id",
                format!("`{}` is not the completing worker `{}`", l.worker, c.worker),
            ));
        }
        Ok((c, l))
    }
}

fn prefix(field: &str, e: Error) -> Error {
    match e {
        Error::InvalidArgument(m) => Error::InvalidArgument(format!("{field}.{m}")),
        other => other,
    }
}

impl TryFrom<pb::FailRequest> for FailReport {
    type Error = Error;
    fn try_from(r: pb::FailRequest) -> Result<Self, Error> {
        let at = task_ref(r.task)?;
        let worker = worker_id("worker_id", r.worker_id)?;
        let class = match pb::FailureClass::try_from(r.class) {
            Ok(pb::FailureClass::Retryable) => FailureClass::Retryable,
            Ok(pb::FailureClass::Permanent) => FailureClass::Permanent,
            Ok(pb::FailureClass::Abandoned) => FailureClass::Abandoned,
            Ok(pb::FailureClass::Unspecified) | Err(_) => return Err(invalid("class", "unknown failure class")),
        };
        let mut message = r.message;
        if message.len() > MAX_FAIL_MESSAGE {
            let mut cut = MAX_FAIL_MESSAGE;
            while !message.is_char_boundary(cut) {
                cut -= 1;
            }
            message.truncate(cut);
        }
        Ok(FailReport { at, worker, class, message })
    }
}

/// Longest settings JSON of a requeue, in bytes.
pub const MAX_SETTINGS_JSON: usize = 64 * 1024;

impl TryFrom<pb::RequeueRequest> for RequeueRequest {
    type Error = Error;
    fn try_from(r: pb::RequeueRequest) -> Result<Self, Error> {
        let stage = stage("stage", &r.stage)?;
        if !stage.is_leased() {
            return Err(invalid("stage", format!("`{stage}` runs in the coordinator; requeue drape, scan or render")));
        }
        let select = match (r.flag.is_empty(), r.dead, r.failed) {
            (false, false, false) => {
                check_component(&r.flag).map_err(|e| invalid("flag", e))?;
                RequeueSelect::Flag(r.flag)
            }
            (true, true, false) => RequeueSelect::Dead,
            (true, false, true) => RequeueSelect::Failed,
            _ => return Err(invalid("flag", "give exactly one of flag, dead and failed")),
        };
        let settings = if r.settings_json.is_empty() {
            None
        } else {
            if r.settings_json.len() > MAX_SETTINGS_JSON {
                return Err(invalid("settings_json", format!("longer than {MAX_SETTINGS_JSON} bytes")));
            }
            let v: serde_json::Value =
                serde_json::from_str(&r.settings_json).map_err(|e| invalid("settings_json", e))?;
            if !v.is_object() {
                return Err(invalid("settings_json", "expected a JSON object"));
            }
            Some(v)
        };
        Ok(RequeueRequest { stage, select, settings })
    }
}

impl From<&RequeueRequest> for pb::RequeueRequest {
    fn from(r: &RequeueRequest) -> Self {
        let (flag, dead, failed) = match &r.select {
            RequeueSelect::Flag(f) => (f.clone(), false, false),
            RequeueSelect::Dead => (String::new(), true, false),
            RequeueSelect::Failed => (String::new(), false, true),
        };
        pb::RequeueRequest {
            stage: r.stage.as_str().into(),
            flag,
            dead,
            failed,
            settings_json: r.settings.as_ref().map(|v| v.to_string()).unwrap_or_default(),
        }
    }
}

impl TryFrom<pb::UploadHeader> for UploadHeader {
    type Error = Error;
    fn try_from(h: pb::UploadHeader) -> Result<Self, Error> {
        let at = task_ref(h.task)?;
        let name = ArtifactName::for_stage(h.name, at.task.stage, &at.task.garment).map_err(|e| invalid("name", e))?;
        Ok(UploadHeader { at, name, size: h.size })
    }
}

/// A heartbeat: the attempt and the worker.
impl TryFrom<pb::HeartbeatRequest> for (AttemptRef, String) {
    type Error = Error;
    fn try_from(r: pb::HeartbeatRequest) -> Result<Self, Error> {
        Ok((task_ref(r.task)?, worker_id("worker_id", r.worker_id)?))
    }
}

/// A download: the attempt and the input's name.
impl TryFrom<pb::FetchRequest> for (AttemptRef, ArtifactName) {
    type Error = Error;
    fn try_from(r: pb::FetchRequest) -> Result<Self, Error> {
        let at = task_ref(r.task)?;
        let name = ArtifactName::new(r.name).map_err(|e| invalid("name", e))?;
        Ok((at, name))
    }
}

impl TryFrom<pb::Task> for LeasedTask {
    type Error = Error;
    fn try_from(t: pb::Task) -> Result<Self, Error> {
        let at = task_ref(t.task)?;
        let config: serde_json::Value = serde_json::from_str(&t.config_json).map_err(|e| invalid("config_json", e))?;
        if !config.is_object() {
            return Err(invalid("config_json", "not a JSON object"));
        }
        let inputs = t
            .inputs
            .into_iter()
            .enumerate()
            .map(|(i, a)| ArtifactEntry::try_from(a).map_err(|e| prefix(&format!("inputs[{i}]"), e)))
            .collect::<Result<Vec<_>, _>>()?;
        if t.lease_ms == 0 {
            return Err(invalid("lease_ms", "zero"));
        }
        Ok(LeasedTask { at, seed: t.seed, config, inputs, lease_ms: t.lease_ms })
    }
}

impl From<&LeasedTask> for pb::Task {
    fn from(t: &LeasedTask) -> Self {
        pb::Task {
            task: Some((&t.at).into()),
            seed: t.seed,
            config_json: t.config.to_string(),
            inputs: t.inputs.iter().map(Into::into).collect(),
            lease_ms: t.lease_ms,
        }
    }
}

impl From<&AttemptRef> for pb::TaskRef {
    fn from(a: &AttemptRef) -> Self {
        pb::TaskRef { garment: a.task.garment.clone(), stage: a.task.stage.as_str().to_owned(), attempt: a.attempt.0 }
    }
}

impl From<&ArtifactEntry> for pb::Artifact {
    fn from(a: &ArtifactEntry) -> Self {
        pb::Artifact { name: a.name.to_string(), size: a.size, sha256: a.sha256.to_vec() }
    }
}

impl From<FailureClass> for pb::FailureClass {
    fn from(c: FailureClass) -> Self {
        match c {
            FailureClass::Retryable => pb::FailureClass::Retryable,
            FailureClass::Permanent => pb::FailureClass::Permanent,
            FailureClass::Abandoned => pb::FailureClass::Abandoned,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tref(g: &str, s: &str, a: u32) -> Option<pb::TaskRef> {
        Some(pb::TaskRef { garment: g.into(), stage: s.into(), attempt: a })
    }

    #[test]
    fn task_refs_are_checked() {
        assert!(AttemptRef::try_from(tref("tee_A", "drape", 1).unwrap()).is_ok());
        for (g, s, a) in [("../x", "drape", 1), ("tee_A", "bake", 1), ("tee_A", "drape", 0), ("", "drape", 1)] {
            let e = AttemptRef::try_from(tref(g, s, a).unwrap()).unwrap_err();
            assert!(matches!(e, Error::InvalidArgument(_)), "{e:?}");
        }
    }

    #[test]
    fn upload_names_must_be_on_the_allow_list() {
        let h = |name: &str| pb::UploadHeader { task: tref("tee_A", "drape", 1), name: name.into(), size: 1 };
        assert!(UploadHeader::try_from(h("tee_A_sim.obj")).is_ok());
        for bad in ["../tee_A_sim.obj", "/tmp/x", "tee_A_sim.obj\0", "dataset_properties.json", "tee_B_sim.obj"] {
            assert!(matches!(UploadHeader::try_from(h(bad)), Err(Error::InvalidArgument(_))), "{bad}");
        }
    }

    #[test]
    fn completions_are_checked() {
        let ok = pb::CompleteRequest {
            task: tref("tee_A", "drape", 2),
            worker_id: "w1".into(),
            artifacts: vec![pb::Artifact { name: "tee_A_sim.obj".into(), size: 3, sha256: vec![0; 32] }],
            stats_json: r#"{"fails":["static_equilibrium"]}"#.into(),
        };
        let c = Completion::try_from(ok.clone()).unwrap();
        assert_eq!(c.stats.fails, vec!["static_equilibrium".to_owned()]);
        let mut bad = ok.clone();
        bad.artifacts[0].sha256 = vec![0; 31];
        assert!(Completion::try_from(bad).is_err());
        let mut bad = ok.clone();
        bad.stats_json = "[1]".into();
        assert!(Completion::try_from(bad).is_err());
        let mut bad = ok;
        bad.worker_id = "w/1".into();
        assert!(Completion::try_from(bad).is_err());
    }

    #[test]
    fn fused_requests_are_checked_part_by_part() {
        let complete = pb::CompleteRequest {
            task: tref("tee_A", "drape", 1),
            worker_id: "w1".into(),
            artifacts: Vec::new(),
            stats_json: String::new(),
        };
        let lease = pb::LeaseRequest { worker_id: "w1".into(), stages: vec!["drape".into()], wait_ms: 0 };
        let ok = pb::CompleteAndLeaseRequest { complete: Some(complete.clone()), lease: Some(lease.clone()) };
        let (c, l) = <(Completion, LeaseRequest)>::try_from(ok.clone()).unwrap();
        assert_eq!((c.worker.as_str(), l.stages.as_slice()), ("w1", &[Stage::Drape][..]));
        let cases = [
            (pb::CompleteAndLeaseRequest { complete: None, ..ok.clone() }, "complete: missing"),
            (pb::CompleteAndLeaseRequest { lease: None, ..ok.clone() }, "lease: missing"),
            (
                pb::CompleteAndLeaseRequest {
                    lease: Some(pb::LeaseRequest { worker_id: "w2".into(), ..lease.clone() }),
                    ..ok.clone()
                },
                "lease.worker_id",
            ),
            (
                pb::CompleteAndLeaseRequest { lease: Some(pb::LeaseRequest { stages: vec![], ..lease }), ..ok.clone() },
                "lease.stages",
            ),
            (
                pb::CompleteAndLeaseRequest {
                    complete: Some(pb::CompleteRequest { task: tref("tee_A", "drape", 0), ..complete }),
                    ..ok
                },
                "complete.task.attempt",
            ),
        ];
        for (req, field) in cases {
            match <(Completion, LeaseRequest)>::try_from(req) {
                Err(Error::InvalidArgument(m)) => assert!(m.starts_with(field), "{m}"),
                other => panic!("{field}: {other:?}"),
            }
        }
    }

    #[test]
    fn every_error_maps_to_its_code() {
        use tonic::Code;
        let cases = [
            (Error::Unauthenticated, Code::Unauthenticated),
            (Error::PermissionDenied("x".into()), Code::PermissionDenied),
            (Error::InvalidArgument("x".into()), Code::InvalidArgument),
            (Error::StaleAttempt { task: "t".into(), attempt: 1, current: "c".into() }, Code::FailedPrecondition),
            (Error::NotFound("x".into()), Code::NotFound),
            (Error::Busy("x".into()), Code::Aborted),
            (Error::TooLarge("x".into()), Code::ResourceExhausted),
            (Error::ShuttingDown, Code::Unavailable),
            (Error::Storage("secret path".into()), Code::Internal),
            (Error::Io("secret path".into()), Code::Internal),
        ];
        for (e, code) in cases {
            let s = tonic::Status::from(e);
            assert_eq!(s.code(), code);
            assert!(!s.message().contains("secret"), "internal details leaked: {}", s.message());
        }
    }
}
