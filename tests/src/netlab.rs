//! Network namespaces for the farm's network-fault tests (we run as root): a coordinator namespace and one
//! namespace per worker, each worker joined to the coordinator by its own veth pair with link-local
//! addresses, so traffic never leaves the namespaces. Faults are nftables rules (drop everything, or a random
//! share of packets) and a tbf rate limit; this kernel has no `netem`. Every namespace is removed when the
//! lab is dropped, on panic too. A machine where this cannot be set up fails the test.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};

/// Run `cmd args` and panic with its output unless it succeeds.
pub fn must(cmd: &str, args: &[&str]) {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{cmd} {args:?}: {e} (iproute2 and nftables are needed; .ci/run installs them)"));
    assert!(
        out.status.success(),
        "{cmd} {}: {}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A set of namespaces named `gf<pid><n>-...`, removed on drop.
#[derive(Debug)]
pub struct NetLab {
    prefix: String,
    namespaces: Vec<String>,
    /// Worker namespaces with their veth name (worker side) and the coordinator's address seen from there.
    pub workers: Vec<WorkerNet>,
}

#[derive(Debug, Clone)]
pub struct WorkerNet {
    pub ns: String,
    /// The worker's end of its veth pair.
    pub dev: String,
    /// The coordinator's end (in the coordinator's namespace).
    pub peer: String,
    /// The coordinator's address on this pair.
    pub coordinator_ip: String,
}

static LABS: AtomicU32 = AtomicU32::new(0);

impl NetLab {
    /// A coordinator namespace and `workers` worker namespaces, linked and up.
    pub fn new(workers: usize) -> NetLab {
        let n = LABS.fetch_add(1, Ordering::Relaxed);
        // Interface names have at most 15 bytes: `gf` + 5 digits of the pid + the lab + `c0`.
        let prefix = format!("gf{:05}{n}", std::process::id() % 100_000);
        let mut lab = NetLab { prefix, namespaces: Vec::new(), workers: Vec::new() };
        let c = lab.add_ns("c");
        for i in 0..workers {
            let ns = lab.add_ns(&format!("w{i}"));
            let (dev, peer) = (format!("{}w{i}", lab.prefix), format!("{}c{i}", lab.prefix));
            must("ip", &["link", "add", &dev, "netns", &ns, "type", "veth", "peer", "name", &peer, "netns", &c]);
            // One /30 of the link-local range per pair.
            let (cip, wip) = (format!("169.254.77.{}", 4 * i + 1), format!("169.254.77.{}", 4 * i + 2));
            must("ip", &["-n", &c, "addr", "add", &format!("{cip}/30"), "dev", &peer]);
            must("ip", &["-n", &ns, "addr", "add", &format!("{wip}/30"), "dev", &dev]);
            must("ip", &["-n", &c, "link", "set", &peer, "up"]);
            must("ip", &["-n", &ns, "link", "set", &dev, "up"]);
            lab.workers.push(WorkerNet { ns, dev, peer, coordinator_ip: cip });
        }
        lab
    }

    fn add_ns(&mut self, name: &str) -> String {
        let ns = format!("{}-{name}", self.prefix);
        must("ip", &["netns", "add", &ns]);
        self.namespaces.push(ns.clone());
        must("ip", &["-n", &ns, "link", "set", "lo", "up"]);
        ns
    }

    pub fn coordinator_ns(&self) -> &str {
        &self.namespaces[0]
    }

    /// `ip netns exec NS exe args...`, as the program and arguments of a `Proc`.
    pub fn exec_args(ns: &str, exe: &Path, args: &[String]) -> Vec<String> {
        let mut v = vec!["netns".to_owned(), "exec".to_owned(), ns.to_owned(), exe.display().to_string()];
        v.extend_from_slice(args);
        v
    }

    /// Load an nftables table into namespace `ns`.
    pub fn nft(ns: &str, ruleset: &str) {
        let path = std::env::temp_dir().join(format!("gf-nft-{}-{ns}.nft", std::process::id()));
        std::fs::write(&path, ruleset).unwrap();
        must("ip", &["netns", "exec", ns, "nft", "-f", &path.display().to_string()]);
        let _ = std::fs::remove_file(&path);
    }

    /// Cut worker `i` off: every packet in or out of its namespace is dropped (silently, as on a dead link).
    pub fn cut(&self, i: usize) {
        Self::nft(
            &self.workers[i].ns,
            "table inet gfcut {\n  chain in { type filter hook input priority 0; policy drop; }\n  \
             chain out { type filter hook output priority 0; policy drop; }\n}\n",
        );
    }

    /// Undo [`Self::cut`].
    pub fn heal(&self, i: usize) {
        must("ip", &["netns", "exec", &self.workers[i].ns, "nft", "delete", "table", "inet", "gfcut"]);
    }

    /// A slow, lossy link for worker `i`: `rate` (tc tbf, both ends) and `loss_percent` of the packets
    /// dropped at random each way (nftables `numgen`).
    pub fn slow(&self, i: usize, rate: &str, loss_percent: u32) {
        let w = &self.workers[i];
        for (ns, dev) in [(w.ns.as_str(), w.dev.as_str()), (self.coordinator_ns(), w.peer.as_str())] {
            must(
                "ip",
                &[
                    "netns", "exec", ns, "tc", "qdisc", "add", "dev", dev, "root", "tbf", "rate", rate, "burst",
                    "32kb", "latency", "200ms",
                ],
            );
        }
        Self::nft(
            &w.ns,
            &format!(
                "table inet gfloss {{\n  chain in {{ type filter hook input priority 0; numgen random mod 100 < {loss_percent} counter drop; }}\n  \
                 chain out {{ type filter hook output priority 0; numgen random mod 100 < {loss_percent} counter drop; }}\n}}\n"
            ),
        );
    }

    /// The nftables ruleset of worker `i`'s namespace (the loss rules' counters show what they dropped).
    pub fn ruleset(&self, i: usize) -> String {
        let out =
            Command::new("ip").args(["netns", "exec", &self.workers[i].ns, "nft", "list", "ruleset"]).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for NetLab {
    fn drop(&mut self) {
        // Deleting a namespace deletes its veth ends (and so both ends of each pair).
        for ns in self.namespaces.iter().rev() {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}
