//! Network namespaces joined by a veth pair, made and removed by a test (needs root and `ip`).
//! Addresses come from 198.18.0.0/15 (RFC 2544, for benchmarks and tests) and exist only
//! inside the namespaces: nothing reaches beyond this machine.

use std::process::Command;

/// Two namespaces, `a` and `b`, with one veth end each: `a` has `addr_a`, `b` has `addr_b`.
/// Dropping it deletes both namespaces (and so the veth pair).
pub struct VethPair {
    /// First namespace's name.
    pub a: String,
    /// Second namespace's name.
    pub b: String,
    /// Address of the veth end in `a`.
    pub addr_a: String,
    /// Address of the veth end in `b`.
    pub addr_b: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl VethPair {
    /// Make the pair, or say why not (not root, no `ip`, no namespace support): the caller
    /// skips with that message.
    pub fn create(tag: &str) -> Result<Self, String> {
        if crane_controller_sdk::clock::effective_uid() != 0 {
            return Err("needs root (ip netns add)".into());
        }
        let n = std::process::id() % 100_000;
        let subnet = n % 250;
        let pair = Self {
            a: format!("crh{tag}a{n}"),
            b: format!("crh{tag}b{n}"),
            addr_a: format!("198.18.{subnet}.1"),
            addr_b: format!("198.18.{subnet}.2"),
        };
        // Leftovers of a killed earlier run with the same pid.
        let _ = ip(&["netns", "del", &pair.a]);
        let _ = ip(&["netns", "del", &pair.b]);
        let (va, vb) = (format!("v{tag}a{n}"), format!("v{tag}b{n}"));
        let steps: Vec<Vec<&str>> = vec![
            vec!["netns", "add", &pair.a],
            vec!["netns", "add", &pair.b],
            vec!["link", "add", &va, "type", "veth", "peer", "name", &vb],
            vec!["link", "set", &va, "netns", &pair.a],
            vec!["link", "set", &vb, "netns", &pair.b],
        ];
        let cidr_a = format!("{}/30", pair.addr_a);
        let cidr_b = format!("{}/30", pair.addr_b);
        let inside: Vec<Vec<&str>> = vec![
            vec!["-n", &pair.a, "addr", "add", &cidr_a, "dev", &va],
            vec!["-n", &pair.b, "addr", "add", &cidr_b, "dev", &vb],
            vec!["-n", &pair.a, "link", "set", &va, "up"],
            vec!["-n", &pair.b, "link", "set", &vb, "up"],
            vec!["-n", &pair.a, "link", "set", "lo", "up"],
            vec!["-n", &pair.b, "link", "set", "lo", "up"],
        ];
        for s in steps.iter().chain(&inside) {
            ip(s)?; // on failure, drop removes what was made
        }
        Ok(pair)
    }

    /// `cmd` run inside namespace `ns` (`ip netns exec`, which execs it: same pid).
    pub fn command_in(ns: &str, program: &std::path::Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns]).arg(program);
        c
    }
}

impl Drop for VethPair {
    fn drop(&mut self) {
        // A veth end left in this namespace by a half-made pair.
        let n = std::process::id() % 100_000;
        let _ = ip(&["link", "del", &format!("vra{n}")]);
        let _ = ip(&["netns", "del", &self.a]);
        let _ = ip(&["netns", "del", &self.b]);
    }
}
