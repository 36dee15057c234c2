//! Bad input at the farm's boundary, against an in-process coordinator on loopback: missing or wrong tokens,
//! a per-worker token used for another worker, stale attempts (including a late completion), artifact names
//! that try to leave the datapoint folder, oversized messages, a garbage template in the config; plus the
//! health service and TLS.

#![allow(clippy::result_large_err)] // tonic::Status, as the client returns it

use garmentfarm::bench::crash::dataset_tree;
use garmentfarm::farm::config::RunConfig;
use garmentfarm::farm::core::Farm;
use garmentfarm::farm::server::{self, Coordinator, ServeOptions};
use garmentfarm::farm::FarmPaths;
use gf_proto::auth::TokenSet;
use gf_proto::pb;
use gf_worker::{ClientOptions, FarmClient};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use tonic::Code;

const TOKEN: &str = "shared-token-0123456789";
const W9_TOKEN: &str = "worker-nine-token-0123456789";
const W8_TOKEN: &str = "worker-eight-token-0123456789";

struct Served {
    rt: tokio::runtime::Runtime,
    coord: Option<Coordinator>,
    farm: Arc<Farm>,
    url: String,
    dir: tempfile::TempDir,
}

impl Served {
    fn start(tls: Option<(PathBuf, PathBuf)>) -> Served {
        Self::start_with(tls, 1.0)
    }

    /// A coordinator whose leases lapse after `lease_seconds` without a heartbeat.
    fn start_with(tls: Option<(PathBuf, PathBuf)>, lease_seconds: f64) -> Served {
        let dir = tempfile::tempdir().unwrap();
        let c = RunConfig::from_value(
            &json!({"seed": 5, "templates": [{"builtin": "tee_basic", "count": 2}], "stages": ["sample", "drape"],
                    "lease_seconds": lease_seconds, "max_attempts": 50, "backoff_seconds": {"base": 0.01, "max": 0.01}}),
            "test",
            Path::new("."),
        )
        .unwrap();
        let paths = FarmPaths::new(&dir.path().join("ds"), None);
        let farm = garmentfarm::farm::run::open_farm(&paths, Some(c), &[]).unwrap();
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        let mut tokens = TokenSet::new(Some(TOKEN.into())).unwrap();
        tokens.add_worker_tokens(&format!("w9 {W9_TOKEN}\nw8 {W8_TOKEN}\n")).unwrap();
        let mut o = ServeOptions::new("127.0.0.1:0".parse().unwrap(), tokens);
        o.max_artifact_bytes = 10 << 20;
        let https = tls.is_some();
        o.tls = tls;
        let coord = rt.block_on(server::start(farm.clone(), o)).unwrap();
        let url = format!("{}://{}", if https { "https" } else { "http" }, coord.addr);
        gf_tests::farm_support::wait_for("sampling", Duration::from_secs(120), || {
            (!farm.sampling_open()).then_some(())
        });
        Served { rt, coord: Some(coord), farm, url, dir }
    }

    fn client(&self, token: Option<&str>) -> FarmClient {
        let _g = self.rt.enter();
        gf_worker::connect(&ClientOptions {
            url: self.url.clone(),
            token: token.map(str::to_owned),
            tls_ca: None,
            tls_domain: None,
        })
        .unwrap()
    }

    fn leased(&self) -> u64 {
        garmentfarm::farm::status::snapshot(&self.farm, garmentfarm::farm::status::TaskList::None)
            .stages
            .iter()
            .map(|c| c.leased)
            .sum()
    }

    fn dataset(&self) -> PathBuf {
        self.dir.path().join("ds")
    }

    fn staged_files(&self) -> usize {
        fn count(d: &Path) -> usize {
            std::fs::read_dir(d)
                .map(|rd| rd.flatten().map(|e| if e.path().is_dir() { count(&e.path()) } else { 1 }).sum())
                .unwrap_or(0)
        }
        count(&FarmPaths::new(&self.dataset(), None).staging())
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if let Some(c) = self.coord.take() {
            self.rt.block_on(c.stop());
        }
    }
}

fn lease_req(worker: &str) -> pb::LeaseRequest {
    pb::LeaseRequest { worker_id: worker.into(), stages: vec!["drape".into()], wait_ms: 2000 }
}

fn lease(s: &Served, c: &mut FarmClient, worker: &str) -> pb::Task {
    s.rt.block_on(c.lease(lease_req(worker))).unwrap().into_inner().task.expect("a task")
}

fn upload(
    s: &Served,
    c: &mut FarmClient,
    task: &pb::TaskRef,
    name: &str,
    size: u64,
    chunks: Vec<Vec<u8>>,
) -> Result<pb::UploadResponse, tonic::Status> {
    let mut msgs = vec![pb::UploadChunk {
        part: Some(pb::upload_chunk::Part::Header(pb::UploadHeader {
            task: Some(task.clone()),
            name: name.into(),
            size,
        })),
    }];
    msgs.extend(chunks.into_iter().map(|d| pb::UploadChunk { part: Some(pb::upload_chunk::Part::Data(d)) }));
    s.rt.block_on(c.upload(tokio_stream::iter(msgs))).map(|r| r.into_inner())
}

fn code<T: std::fmt::Debug>(r: Result<T, tonic::Status>) -> Code {
    r.expect_err("the call must fail").code()
}

#[test]
fn calls_without_a_valid_token_are_unauthenticated_and_change_nothing() {
    let s = Served::start(None);
    for token in [None, Some("wrong-token-0123456789")] {
        let mut c = s.client(token);
        assert_eq!(code(s.rt.block_on(c.lease(lease_req("w1")))), Code::Unauthenticated);
        assert_eq!(code(s.rt.block_on(c.status(pb::StatusRequest { tasks: true }))), Code::Unauthenticated);
        let t = pb::TaskRef { garment: "x".into(), stage: "drape".into(), attempt: 1 };
        let hb = pb::HeartbeatRequest { task: Some(t.clone()), worker_id: "w1".into() };
        assert_eq!(code(s.rt.block_on(c.heartbeat(hb))), Code::Unauthenticated);
        assert_eq!(code(upload(&s, &mut c, &t, "x_sim.obj", 1, vec![vec![1]])), Code::Unauthenticated);
    }
    assert_eq!(s.leased(), 0, "no lease was handed out");
    assert_eq!(s.staged_files(), 0);
}

#[test]
fn a_per_worker_token_acts_only_as_its_worker() {
    let s = Served::start(None);
    let mut c = s.client(Some(W9_TOKEN));
    assert_eq!(code(s.rt.block_on(c.lease(lease_req("w8")))), Code::PermissionDenied);
    assert_eq!(s.leased(), 0);
    let t = lease(&s, &mut c, "w9");
    assert_eq!(t.task.unwrap().attempt, 1);
}

#[test]
fn requeue_needs_the_shared_token_and_valid_arguments_and_otherwise_changes_nothing() {
    let s = Served::start(None);
    let req = |flag: &str, dead: bool, failed: bool, stage: &str, settings: &str| pb::RequeueRequest {
        stage: stage.into(),
        flag: flag.into(),
        dead,
        failed,
        settings_json: settings.into(),
    };
    let generation = s.farm.with_state(|st| st.generation);
    let mut anyone = s.client(None);
    assert_eq!(code(s.rt.block_on(anyone.requeue(req("", true, false, "drape", "")))), Code::Unauthenticated);
    let mut w9 = s.client(Some(W9_TOKEN));
    assert_eq!(code(s.rt.block_on(w9.requeue(req("", true, false, "drape", "")))), Code::PermissionDenied);
    let mut op = s.client(Some(TOKEN));
    let bad = [
        req("", false, false, "drape", ""),
        req("slid_off", true, false, "drape", ""),
        req("", true, false, "sample", ""),
        req("", true, false, "render", ""),
        req("../x", false, false, "drape", ""),
        req("", true, false, "drape", "[1]"),
        req("", true, false, "drape", r#"{"max_stepz": 1}"#),
    ];
    for r in bad {
        let what = format!("{r:?}");
        assert_eq!(code(s.rt.block_on(op.requeue(r))), Code::InvalidArgument, "{what}");
    }
    assert_eq!(s.farm.with_state(|st| st.generation), generation, "nothing changed");
    // Nothing is finished yet: a valid request matches nothing.
    let r = s.rt.block_on(op.requeue(req("", false, true, "drape", r#"{"max_steps": 5}"#))).unwrap().into_inner();
    assert!(r.garments.is_empty() && r.downstream == 0, "{r:?}");
    assert_eq!(s.farm.with_state(|st| st.generation), generation);
}

#[test]
fn a_lease_belongs_to_its_worker_and_every_call_from_another_is_denied_and_changes_nothing() {
    // A long lease: nothing here may lapse on a loaded machine.
    let s = Served::start_with(None, 600.0);
    let (mut owner, mut other, mut shared) =
        (s.client(Some(W9_TOKEN)), s.client(Some(W8_TOKEN)), s.client(Some(TOKEN)));
    let t = lease(&s, &mut owner, "w9").task.unwrap();
    let name = format!("{}_sim.obj", t.garment);
    let staged = s.staged_files();
    // w8, with its own valid token, names w9's task and attempt in every call; the shared token naming
    // another worker is denied the same way.
    for (c, worker) in [(&mut other, "w8"), (&mut shared, "w7")] {
        let hb = pb::HeartbeatRequest { task: Some(t.clone()), worker_id: worker.into() };
        assert_eq!(code(s.rt.block_on(c.heartbeat(hb))), Code::PermissionDenied, "heartbeat as {worker}");
        let done = pb::CompleteRequest {
            task: Some(t.clone()),
            worker_id: worker.into(),
            artifacts: vec![],
            stats_json: "{}".into(),
        };
        assert_eq!(code(s.rt.block_on(c.complete(done))), Code::PermissionDenied, "complete as {worker}");
        let fail = pb::FailRequest {
            task: Some(t.clone()),
            worker_id: worker.into(),
            class: pb::FailureClass::Permanent as i32,
            message: "not mine".into(),
        };
        assert_eq!(code(s.rt.block_on(c.fail(fail))), Code::PermissionDenied, "fail as {worker}");
    }
    // Uploads and downloads name no worker: the per-worker token decides.
    assert_eq!(code(upload(&s, &mut other, &t, &name, 3, vec![b"bad".to_vec()])), Code::PermissionDenied);
    let fetch = pb::FetchRequest { task: Some(t.clone()), name: "specification.json".into() };
    assert_eq!(code(s.rt.block_on(other.fetch(fetch.clone()))), Code::PermissionDenied);
    // Nothing changed: the lease is still w9's, nothing was staged, and w9 carries on and delivers.
    assert_eq!(s.leased(), 1);
    assert_eq!(s.staged_files(), staged);
    let hb = pb::HeartbeatRequest { task: Some(t.clone()), worker_id: "w9".into() };
    s.rt.block_on(owner.heartbeat(hb)).unwrap();
    let mut stream = s.rt.block_on(owner.fetch(fetch)).unwrap().into_inner();
    let first = s.rt.block_on(stream.message()).unwrap().expect("the spec");
    assert!(!first.data.is_empty());
    let up = upload(&s, &mut owner, &t, &name, 3, vec![b"new".to_vec()]).unwrap().artifact.unwrap();
    let done = pb::CompleteRequest {
        task: Some(t.clone()),
        worker_id: "w9".into(),
        artifacts: vec![up],
        stats_json: "{}".into(),
    };
    assert!(!s.rt.block_on(owner.complete(done)).unwrap().into_inner().duplicate);
    assert_eq!(std::fs::read(s.dataset().join(&t.garment).join(&name)).unwrap(), b"new");
}

fn fused(task: &pb::TaskRef, complete_as: &str, lease_as: &str) -> pb::CompleteAndLeaseRequest {
    pb::CompleteAndLeaseRequest {
        complete: Some(pb::CompleteRequest {
            task: Some(task.clone()),
            worker_id: complete_as.into(),
            artifacts: vec![],
            stats_json: "{}".into(),
        }),
        lease: Some(pb::LeaseRequest { wait_ms: 0, ..lease_req(lease_as) }),
    }
}

#[test]
fn complete_and_lease_is_owned_by_the_leasing_worker_and_a_refused_one_leases_nothing() {
    // A long lease: nothing here may lapse on a loaded machine. Two garments: two drape tasks.
    let s = Served::start_with(None, 600.0);
    let (mut owner, mut other, shared) = (s.client(Some(W9_TOKEN)), s.client(Some(W8_TOKEN)), s.client(Some(TOKEN)));
    let t = lease(&s, &mut owner, "w9").task.unwrap();
    let generation = s.farm.with_state(|st| st.generation);
    // Another worker's own token naming w9's attempt; the shared token naming another worker; w8's token
    // naming w9; parts naming two workers; a stale attempt. Every one is refused and leases nothing.
    let stale = pb::TaskRef { attempt: t.attempt + 1, ..t.clone() };
    let refused = [
        (other.clone(), fused(&t, "w8", "w8"), Code::PermissionDenied),
        (shared.clone(), fused(&t, "w7", "w7"), Code::PermissionDenied),
        (other.clone(), fused(&t, "w9", "w9"), Code::PermissionDenied),
        (shared, fused(&t, "w9", "w8"), Code::InvalidArgument),
        (owner.clone(), fused(&stale, "w9", "w9"), Code::FailedPrecondition),
    ];
    for (i, (mut c, req, want)) in refused.into_iter().enumerate() {
        assert_eq!(code(s.rt.block_on(c.complete_and_lease(req))), want, "case {i}");
    }
    assert_eq!((s.leased(), s.farm.with_state(|st| st.generation)), (1, generation), "nothing changed");
    // The owner delivers and gets the other garment's task in the same call.
    let r = s.rt.block_on(owner.complete_and_lease(fused(&t, "w9", "w9"))).unwrap().into_inner();
    assert!(!r.complete.unwrap().duplicate);
    let next = r.lease.unwrap().task.expect("the next task").task.unwrap();
    assert_ne!(next.garment, t.garment);
    assert_eq!(s.leased(), 1);
    // A retry of that call (its answer lost) is a duplicate, changes nothing, and gets the same task again.
    let r = s.rt.block_on(owner.complete_and_lease(fused(&t, "w9", "w9"))).unwrap().into_inner();
    assert!(r.complete.unwrap().duplicate);
    let again = r.lease.unwrap().task.expect("the same task");
    assert_eq!(again.task.unwrap(), next);
    assert_eq!(s.leased(), 1);
    // The next task is w9's: w8 cannot deliver it, w9 can, and then the run is complete.
    assert_eq!(code(s.rt.block_on(other.complete_and_lease(fused(&next, "w8", "w8")))), Code::PermissionDenied);
    let r = s.rt.block_on(owner.complete_and_lease(fused(&next, "w9", "w9"))).unwrap().into_inner();
    assert!(!r.complete.unwrap().duplicate);
    assert!(r.lease.unwrap().run_complete);
    let m = &s.farm.metrics;
    assert_eq!(m.completions.get(gf_task::Stage::Drape), 2, "each task accepted once");
}

#[test]
fn artifact_names_that_leave_the_folder_are_invalid_and_nothing_is_written() {
    let s = Served::start(None);
    let before = dataset_tree(&s.dataset()).unwrap();
    let mut c = s.client(Some(TOKEN));
    let t = lease(&s, &mut c, "w1").task.unwrap();
    let g = t.garment.clone();
    for name in [
        format!("../{g}_sim.obj"),
        format!("{g}/../../x_sim.obj"),
        "/etc/passwd".into(),
        format!("{g}_sim.obj\0"),
        "..".into(),
        "dataset_properties.json".into(),
        "specification.json".into(),
        format!("{g}_sim.obj/x"),
    ] {
        assert_eq!(code(upload(&s, &mut c, &t, &name, 3, vec![b"abc".to_vec()])), Code::InvalidArgument, "{name:?}");
    }
    // A manifest with such a name is refused as well.
    let bad = pb::CompleteRequest {
        task: Some(t.clone()),
        worker_id: "w1".into(),
        artifacts: vec![pb::Artifact { name: format!("../{g}_sim.obj"), size: 3, sha256: vec![0; 32] }],
        stats_json: String::new(),
    };
    assert_eq!(code(s.rt.block_on(c.complete(bad))), Code::InvalidArgument);
    // A manifest naming a file that was never uploaded is refused too, and the attempt keeps its lease.
    let missing = pb::CompleteRequest {
        task: Some(t.clone()),
        worker_id: "w1".into(),
        artifacts: vec![pb::Artifact { name: format!("{g}_sim.obj"), size: 3, sha256: vec![0; 32] }],
        stats_json: String::new(),
    };
    assert_eq!(code(s.rt.block_on(c.complete(missing))), Code::InvalidArgument);
    assert_eq!(s.staged_files(), 0);
    assert_eq!(dataset_tree(&s.dataset()).unwrap().keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
    assert_eq!(s.leased(), 1);
}

#[test]
fn oversized_messages_and_uploads_are_rejected() {
    let s = Served::start(None);
    let mut c = s.client(Some(TOKEN));
    let t = lease(&s, &mut c, "w1").task.unwrap();
    let name = format!("{}_sim.obj", t.garment);
    // One message over the 4 MiB limit.
    let big = vec![0u8; gf_proto::MAX_MESSAGE_BYTES + 1024];
    let r = upload(&s, &mut c, &t, &name, big.len() as u64, vec![big]);
    assert!(
        matches!(r.as_ref().map_err(|e| e.code()), Err(Code::OutOfRange | Code::ResourceExhausted | Code::Internal)),
        "{r:?}"
    );
    // More bytes than announced, and an announced size over the artifact limit.
    assert_eq!(code(upload(&s, &mut c, &t, &name, 2, vec![b"abc".to_vec()])), Code::ResourceExhausted);
    assert_eq!(code(upload(&s, &mut c, &t, &name, 11 << 20, vec![b"abc".to_vec()])), Code::ResourceExhausted);
    // Fewer bytes than announced.
    assert_eq!(code(upload(&s, &mut c, &t, &name, 10, vec![b"abc".to_vec()])), Code::InvalidArgument);
    assert_eq!(s.staged_files(), 0);
    assert!(!s.dataset().join(&t.garment).join(&name).exists());
}

#[test]
fn stale_attempts_fail_their_precondition_and_a_late_completion_is_rejected() {
    let s = Served::start(None);
    let mut c = s.client(Some(TOKEN));
    let first = lease(&s, &mut c, "late").task.unwrap();
    let name = format!("{}_sim.obj", first.garment);
    // "late" stops (no heartbeat) past its lease; "w2" gets the task as attempt 2.
    let second = gf_tests::farm_support::wait_for("the lease to lapse", Duration::from_secs(60), || {
        let t = s.rt.block_on(c.lease(lease_req("w2"))).unwrap().into_inner().task?.task?;
        (t.garment == first.garment).then_some(t)
    });
    assert_eq!(second.attempt, 2);
    let hb = pb::HeartbeatRequest { task: Some(first.clone()), worker_id: "late".into() };
    assert_eq!(code(s.rt.block_on(c.heartbeat(hb))), Code::FailedPrecondition);
    assert_eq!(code(upload(&s, &mut c, &first, &name, 3, vec![b"old".to_vec()])), Code::FailedPrecondition);
    // The real delivery of attempt 2.
    let up = upload(&s, &mut c, &second, &name, 3, vec![b"new".to_vec()]).unwrap().artifact.unwrap();
    let done = pb::CompleteRequest {
        task: Some(second.clone()),
        worker_id: "w2".into(),
        artifacts: vec![up.clone()],
        stats_json: "{}".into(),
    };
    assert!(!s.rt.block_on(c.complete(done.clone())).unwrap().into_inner().duplicate);
    assert!(
        s.rt.block_on(c.complete(done)).unwrap().into_inner().duplicate,
        "a repeated completion is acknowledged without effect"
    );
    // The late completion of attempt 1 is rejected and changes nothing.
    let late = pb::CompleteRequest {
        task: Some(first.clone()),
        worker_id: "late".into(),
        artifacts: vec![up],
        stats_json: "{}".into(),
    };
    assert_eq!(code(s.rt.block_on(c.complete(late))), Code::FailedPrecondition);
    let fail = pb::FailRequest {
        task: Some(first),
        worker_id: "late".into(),
        class: pb::FailureClass::Retryable as i32,
        message: "x".into(),
    };
    assert_eq!(code(s.rt.block_on(c.fail(fail))), Code::FailedPrecondition);
    assert_eq!(std::fs::read(s.dataset().join(&second.garment).join(&name)).unwrap(), b"new");
    // The metrics saw it: four refused calls of attempt 1 (heartbeat, upload, complete, fail), lapsed leases
    // (attempt 1, and any lease of the other garment w2 took while waiting) each queued again, one accepted
    // completion.
    let m = &s.farm.metrics;
    let stage = gf_task::Stage::Drape;
    assert_eq!(m.refused.get(stage), 4);
    assert!(m.expired.get(stage) >= 1 && m.retries.get(stage) == m.expired.get(stage));
    assert_eq!((m.completions.get(stage), m.dead_letters.get(stage)), (1, 0));
    assert!(m.leases.get(stage) >= 2);
}

#[test]
fn the_health_service_reports_serving_without_a_token() {
    let s = Served::start(None);
    let _g = s.rt.enter();
    let ch = tonic::transport::Endpoint::from_shared(s.url.clone()).unwrap().connect_lazy();
    let mut h = tonic_health::pb::health_client::HealthClient::new(ch);
    for service in ["", "garmentfarm.v1.Farm"] {
        let r =
            s.rt.block_on(h.check(tonic_health::pb::HealthCheckRequest { service: service.into() }))
                .unwrap()
                .into_inner();
        assert_eq!(r.status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32, "{service:?}");
    }
}

#[test]
fn a_garbage_template_in_the_config_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("garbage.json");
    std::fs::write(&bad, "{\"pattern\": {\"panels\": 7}}").unwrap();
    let cfg = dir.path().join("config.json");
    std::fs::write(&cfg, json!({"templates": [{"path": "garbage.json", "count": 2}]}).to_string()).unwrap();
    let out = dir.path().join("out");
    let o = out.display().to_string();
    let c = cfg.display().to_string();
    assert_eq!(gf_tests::garmentfarm(&["run", &c, "-o", &o]), 2);
    assert_eq!(gf_tests::garmentfarm(&["coordinator", "--config", &c, "--data", &o, "--listen", "127.0.0.1:0"]), 2);
    assert!(!out.exists());
    assert!(!garmentfarm::farm::default_db(&out).exists());
    let e = RunConfig::from_file(&cfg).unwrap_err().to_string();
    assert!(e.contains("config.json: $.templates[0]") && e.contains("garbage.json"), "{e}");
}

#[test]
fn tls_serves_workers_that_check_the_certificate() {
    let dir = tempfile::tempdir().unwrap();
    let (cert, key) = (dir.path().join("cert.pem"), dir.path().join("key.pem"));
    // A self-signed certificate for localhost, made here (no tool needed).
    let made = rcgen::generate_simple_self_signed(vec!["localhost".to_owned()]).unwrap();
    std::fs::write(&cert, made.cert.pem()).unwrap();
    std::fs::write(&key, made.key_pair.serialize_pem()).unwrap();
    let s = Served::start(Some((cert.clone(), key)));
    let _g = s.rt.enter();
    let opts = |ca: Option<PathBuf>| ClientOptions {
        url: s.url.clone(),
        token: Some(TOKEN.into()),
        tls_ca: ca,
        tls_domain: Some("localhost".into()),
    };
    let mut c = gf_worker::connect(&opts(Some(cert))).unwrap();
    let r = s.rt.block_on(c.status(pb::StatusRequest { tasks: false })).unwrap().into_inner();
    assert_eq!(r.garments, 2);
    assert!(gf_worker::connect(&opts(None)).is_err(), "https without a CA is refused by the client");
    let mut plain = gf_worker::connect(&ClientOptions {
        url: s.url.replace("https", "http"),
        token: Some(TOKEN.into()),
        tls_ca: None,
        tls_domain: None,
    })
    .unwrap();
    assert!(s.rt.block_on(plain.status(pb::StatusRequest { tasks: false })).is_err(), "plain text is not served");
}

#[test]
fn a_dataset_with_another_runs_database_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.json");
    std::fs::write(&cfg, json!({"seed": 1, "templates": [{"builtin": "tee_basic", "count": 2}]}).to_string()).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for d in [&a, &b] {
        assert_eq!(gf_tests::garmentfarm(&["run", cfg.to_str().unwrap(), "-o", d.to_str().unwrap(), "--quiet"]), 0);
    }
    let before = dataset_tree(&b).unwrap();
    // b's folder with a's database.
    let a_db = dir.path().join("a.garmentfarm-db");
    let paths = FarmPaths::new(&b, Some(&a_db));
    let err = garmentfarm::farm::run::open_farm(&paths, None, &[]).unwrap_err().to_string();
    assert!(err.contains("belongs to the run of dataset `a`") && err.contains("`b`"), "{err}");
    let code = gf_tests::garmentfarm(&["run", "-o", b.to_str().unwrap(), "--db", a_db.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 2);
    assert_eq!(dataset_tree(&b).unwrap(), before, "nothing in the dataset changed");
}

#[test]
fn a_staged_artifact_corrupted_or_truncated_before_completion_is_detected_and_never_lands() {
    let s = Served::start_with(None, 600.0);
    let mut c = s.client(Some(TOKEN));
    let t = lease(&s, &mut c, "w1").task.unwrap();
    let name = format!("{}_sim.obj", t.garment);
    let staged = FarmPaths::new(&s.dataset(), None)
        .staging()
        .join(&t.garment)
        .join(&t.stage)
        .join(t.attempt.to_string())
        .join(&name);
    let landed = s.dataset().join(&t.garment).join(&name);
    let complete = |c: &mut FarmClient, up: pb::Artifact| {
        let done = pb::CompleteRequest {
            task: Some(t.clone()),
            worker_id: "w1".into(),
            artifacts: vec![up],
            stats_json: "{}".into(),
        };
        s.rt.block_on(c.complete(done))
    };
    for damage in [b"bad!".as_slice(), b"ab".as_slice()] {
        let up = upload(&s, &mut c, &t, &name, 4, vec![b"good".to_vec()]).unwrap().artifact.unwrap();
        // The disk changes the staged bytes (same size, then truncated) between upload and completion.
        std::fs::write(&staged, damage).unwrap();
        let e = complete(&mut c, up).expect_err("a damaged artifact is refused");
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(e.message().contains("does not match the manifest"), "{}", e.message());
        assert!(!landed.exists(), "nothing reaches the dataset");
    }
    // The attempt keeps its lease: a fresh upload completes it.
    let up = upload(&s, &mut c, &t, &name, 4, vec![b"good".to_vec()]).unwrap().artifact.unwrap();
    assert!(!complete(&mut c, up).unwrap().into_inner().duplicate);
    assert_eq!(std::fs::read(&landed).unwrap(), b"good");
}
