//! Progress of a run: per stage done / leased / failed / dead, throughput and ETA. The same snapshot comes
//! from a running coordinator (the `Status` call), from its status file, or from a stopped run's database.

use super::core::Farm;
use super::record::TaskState;
use gf_proto::pb;
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::time::Instant;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageCounts {
    pub stage: String,
    pub waiting: u64,
    pub ready: u64,
    pub leased: u64,
    pub done: u64,
    pub retrying: u64,
    pub dead: u64,
    pub skipped: u64,
}

impl StageCounts {
    pub fn total(&self) -> u64 {
        self.waiting + self.ready + self.leased + self.done + self.dead + self.skipped
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskError {
    pub attempt: u32,
    pub class: String,
    pub message: String,
    pub worker: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskInfo {
    pub garment: String,
    pub stage: String,
    pub state: String,
    pub attempt: u32,
    /// The accepted attempt (done tasks), else 0.
    pub accepted_attempt: u32,
    pub errors: Vec<TaskError>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub dataset: String,
    pub garments: u64,
    pub complete: bool,
    pub stages: Vec<StageCounts>,
    pub throughput: f64,
    pub eta_seconds: f64,
    pub workers: u32,
    pub tasks: Vec<TaskInfo>,
}

/// Take a snapshot; with `all_tasks`, every task is listed, else only those with errors or not done.
pub fn snapshot(farm: &Farm, tasks: TaskList) -> Snapshot {
    farm.with_state(|st| {
        let now = Instant::now();
        let mut stages: Vec<StageCounts> = farm
            .config()
            .stages
            .iter()
            .map(|s| StageCounts { stage: s.as_str().into(), ..Default::default() })
            .collect();
        // Each stage's place in `stages`, looked up by the stage itself (a million tasks, no string compares).
        let mut place = [usize::MAX; gf_task::Stage::ALL.len()];
        for (k, s) in farm.config().stages.iter().enumerate() {
            place[*s as usize] = k;
        }
        let mut list = Vec::new();
        for t in &st.tasks {
            let Some(c) = stages.get_mut(place[t.id.stage as usize]) else { continue };
            let accepted = match &t.rec.state {
                TaskState::Waiting => {
                    c.waiting += 1;
                    0
                }
                TaskState::Ready { .. } => {
                    c.ready += 1;
                    if !t.rec.errors.is_empty() {
                        c.retrying += 1;
                    }
                    0
                }
                TaskState::Leased { .. } => {
                    c.leased += 1;
                    0
                }
                TaskState::Done { attempt, .. } => {
                    c.done += 1;
                    *attempt
                }
                TaskState::Dead => {
                    c.dead += 1;
                    0
                }
                TaskState::Skipped => {
                    c.skipped += 1;
                    0
                }
            };
            let attempt = t.rec.attempts;
            let listed = match tasks {
                TaskList::None => false,
                TaskList::Problems => !t.rec.errors.is_empty() || matches!(t.rec.state, TaskState::Dead),
                TaskList::All => true,
            };
            if listed {
                list.push(TaskInfo {
                    garment: t.id.garment.clone(),
                    stage: t.id.stage.as_str().into(),
                    state: t.rec.state.name().into(),
                    attempt,
                    accepted_attempt: accepted,
                    errors: t
                        .rec
                        .errors
                        .iter()
                        .map(|e| TaskError {
                            attempt: e.attempt,
                            class: e.class.clone(),
                            message: e.message.clone(),
                            worker: e.worker.clone(),
                        })
                        .collect(),
                });
            }
        }
        // Dead letters first, then by task.
        list.sort_by(|a, b| {
            (b.state == "dead").cmp(&(a.state == "dead")).then((&a.garment, &a.stage).cmp(&(&b.garment, &b.stage)))
        });
        let throughput = st.throughput(now);
        let eta = if st.remaining == 0 {
            0.0
        } else if throughput > 0.0 {
            st.remaining as f64 / throughput
        } else {
            -1.0
        };
        let workers = st.workers.values().filter(|t| now.duration_since(**t).as_secs() < 60).count() as u32;
        Snapshot {
            dataset: farm.paths.dataset.display().to_string(),
            garments: farm.plan.garments.len() as u64,
            complete: st.remaining == 0,
            stages,
            throughput,
            eta_seconds: eta,
            workers,
            tasks: list,
        }
    })
}

/// Which tasks a snapshot lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskList {
    None,
    /// Tasks with errors and dead letters.
    Problems,
    All,
}

impl From<&Snapshot> for pb::StatusResponse {
    fn from(s: &Snapshot) -> Self {
        pb::StatusResponse {
            dataset: s.dataset.clone(),
            stages: s
                .stages
                .iter()
                .map(|c| pb::StageCounts {
                    stage: c.stage.clone(),
                    waiting: c.waiting,
                    ready: c.ready,
                    leased: c.leased,
                    done: c.done,
                    retrying: c.retrying,
                    dead: c.dead,
                    skipped: c.skipped,
                })
                .collect(),
            garments: s.garments,
            complete: s.complete,
            throughput: s.throughput,
            eta_seconds: s.eta_seconds,
            workers: s.workers,
            tasks: s
                .tasks
                .iter()
                .map(|t| pb::TaskInfo {
                    garment: t.garment.clone(),
                    stage: t.stage.clone(),
                    state: t.state.clone(),
                    attempt: t.attempt,
                    accepted_attempt: t.accepted_attempt,
                    errors: t
                        .errors
                        .iter()
                        .map(|e| pb::TaskError {
                            attempt: e.attempt,
                            class: e.class.clone(),
                            message: e.message.clone(),
                            worker_id: e.worker.clone(),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl From<pb::StatusResponse> for Snapshot {
    fn from(s: pb::StatusResponse) -> Self {
        Snapshot {
            dataset: s.dataset,
            garments: s.garments,
            complete: s.complete,
            stages: s
                .stages
                .into_iter()
                .map(|c| StageCounts {
                    stage: c.stage,
                    waiting: c.waiting,
                    ready: c.ready,
                    leased: c.leased,
                    done: c.done,
                    retrying: c.retrying,
                    dead: c.dead,
                    skipped: c.skipped,
                })
                .collect(),
            throughput: s.throughput,
            eta_seconds: s.eta_seconds,
            workers: s.workers,
            tasks: s
                .tasks
                .into_iter()
                .map(|t| TaskInfo {
                    garment: t.garment,
                    stage: t.stage,
                    state: t.state,
                    attempt: t.attempt,
                    accepted_attempt: t.accepted_attempt,
                    errors: t
                        .errors
                        .into_iter()
                        .map(|e| TaskError {
                            attempt: e.attempt,
                            class: e.class,
                            message: e.message,
                            worker: e.worker_id,
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

fn duration_text(secs: f64) -> String {
    if secs < 0.0 {
        return "unknown".into();
    }
    let s = secs.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s / 60 % 60),
    }
}

impl Snapshot {
    /// Finished tasks (done, dead or skipped) and all tasks.
    pub fn progress(&self) -> (u64, u64) {
        let done = self.stages.iter().map(|c| c.done + c.dead + c.skipped).sum();
        (done, self.stages.iter().map(StageCounts::total).sum())
    }

    /// The human form `garmentfarm status` prints.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let (done, total) = self.progress();
        let _ = writeln!(
            s,
            "{}: {} garments, {done}/{total} tasks finished{}",
            self.dataset,
            self.garments,
            if self.complete { " (complete)" } else { "" }
        );
        let _ = writeln!(
            s,
            "{:<8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "stage", "done", "leased", "ready", "waiting", "retrying", "dead", "skipped"
        );
        for c in &self.stages {
            let _ = writeln!(
                s,
                "{:<8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
                c.stage, c.done, c.leased, c.ready, c.waiting, c.retrying, c.dead, c.skipped
            );
        }
        let _ = writeln!(
            s,
            "throughput {:.2} tasks/s, ETA {}, {} worker(s) seen in the last minute",
            self.throughput,
            duration_text(self.eta_seconds),
            self.workers
        );
        for t in &self.tasks {
            let _ = writeln!(s, "  {}/{}: {} (attempt {})", t.garment, t.stage, t.state, t.attempt);
            for e in &t.errors {
                let _ = writeln!(s, "    attempt {} [{}] on {}: {}", e.attempt, e.class, e.worker, e.message);
            }
        }
        s
    }
}
