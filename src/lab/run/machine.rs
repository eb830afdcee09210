//! What a run records of where it ran: the machine (host, CPU, OS) and the versions of
//! shadelab and of the graphics crates it was built with.

/// The machine: host name, CPU model and count, OS.
pub(super) fn machine() -> String {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let host = read("/etc/hostname").trim().to_string();
    let cpuinfo = read("/proc/cpuinfo");
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|l| l.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let os = read("/etc/os-release")
        .lines()
        .find_map(|l| l.strip_prefix("PRETTY_NAME="))
        .map(|l| l.trim_matches('"').to_string())
        .unwrap_or_else(|| std::env::consts::OS.to_string());
    format!("{host}: {cpus} × {model}, {os}")
}

/// The versions of shadelab and of the graphics crates it was built with (from Cargo.lock).
pub(super) fn versions() -> std::collections::BTreeMap<String, String> {
    let lock = include_str!("../../../Cargo.lock");
    let mut out = std::collections::BTreeMap::new();
    out.insert("shadelab".into(), env!("CARGO_PKG_VERSION").into());
    for name in ["wgpu", "naga", "nv-flip", "tiny-skia"] {
        let entry = format!("name = \"{name}\"\nversion = \"");
        if let Some(at) = lock.find(&entry) {
            let rest = &lock[at + entry.len()..];
            if let Some(end) = rest.find('"') {
                out.insert(name.into(), rest[..end].into());
            }
        }
    }
    out
}
