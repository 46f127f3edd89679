//! LIDA's sensory memory as a process of the mind, a drop-in replacement for
//! `python -m services.sensory_memory.main`: the same keys, schemas, pacing and messages.

pub mod core;
pub mod declaration;
pub mod envelope;
pub mod lockstep;
pub mod pyrepr;
pub mod schemas;
pub mod settings;
pub mod shell;
pub mod trust;
pub mod wiring;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Keep the process on the CPUs it was given (LIDA_CPUS).
fn pin_cpus(cpus: &[usize]) -> Result<(), String> {
    let count = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    let count = if count < 1 { 1 } else { count as usize };
    let mut wanted: Vec<usize> = cpus.iter().copied().filter(|c| *c < count).collect();
    wanted.sort();
    wanted.dedup();
    if wanted.is_empty() {
        let shown: Vec<String> = cpus.iter().map(|c| c.to_string()).collect();
        return Err(format!("LIDA_CPUS={}: none of these CPUs exist here", shown.join(",")));
    }
    unsafe {
        let mut available: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut available) != 0 {
            return Ok(());
        }
        let now: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|c| libc::CPU_ISSET(*c, &available)).collect();
        if now != wanted {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for c in &wanted {
                libc::CPU_SET(*c, &mut set);
            }
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(format!(
                    "LIDA_CPUS: cannot pin to CPUs {:?}: {}",
                    wanted,
                    std::io::Error::last_os_error()
                ));
            }
        }
    }
    Ok(())
}

fn cannot_start(message: &str) -> i32 {
    eprintln!("{}: cannot start: {message}", shell::NAME);
    2
}

/// The process: settings, declaration, core, shell. Returns the exit code.
pub fn run_process() -> i32 {
    let env: std::collections::HashMap<String, String> = std::env::vars().collect();
    let settings = match settings::from_env(&env) {
        Ok(s) => s,
        Err(e) => return cannot_start(&e),
    };
    let log = shell::Log::new(&settings.log_level);
    if let Err(e) = pin_cpus(&settings.cpus) {
        return cannot_start(&e);
    }
    let registry = match schemas::Registry::load(&settings.schemas_dir()) {
        Ok(r) => r,
        Err(e) => return cannot_start(&e),
    };
    let mind_path = settings.mind_path();
    let mind = match wiring::load(&mind_path, &registry.names()) {
        Ok(m) => m,
        Err(e) => return cannot_start(&e),
    };
    let Some(module) = mind.module(shell::NAME) else {
        let known: Vec<&str> = mind.modules.iter().map(|m| m.name.as_str()).collect();
        return cannot_start(&format!(
            "{}: no module named '{}'; known: {}",
            mind_path.display(),
            shell::NAME,
            known.join(", ")
        ));
    };
    if module.clock {
        return cannot_start(&format!("{}: {} cannot be the clock module", mind_path.display(), shell::NAME));
    }
    for (channel, schema) in &module.publishes {
        if !matches!((channel.as_str(), schema.as_str()), ("features", "features") | ("dorsal", "dorsal")) {
            return cannot_start(&format!(
                "{}: modules.{}.publishes.{channel}: this program publishes features = \"features\" and dorsal = \"dorsal\"",
                mind_path.display(),
                shell::NAME
            ));
        }
    }
    let params = match declaration::section(&settings.scenario_file(), &settings.scenarios_dir(), shell::NAME) {
        Ok(p) => p,
        Err(e) => return cannot_start(&e),
    };
    let stopping = Arc::new(AtomicBool::new(false));
    let inbox = Arc::new(shell::Inbox::default());
    {
        let (stopping, inbox) = (stopping.clone(), inbox.clone());
        let mut signals = match signal_hook::iterator::Signals::new([libc::SIGTERM, libc::SIGINT]) {
            Ok(s) => s,
            Err(e) => return cannot_start(&format!("cannot handle signals: {e}")),
        };
        std::thread::spawn(move || {
            for signal in signals.forever() {
                let name = if signal == libc::SIGTERM { "SIGTERM" } else { "SIGINT" };
                log.info(&format!("{}: stopping on {name}", shell::NAME));
                stopping.store(true, Ordering::SeqCst);
                inbox.wake();
            }
        });
    }
    let core = core::SensoryMemory::new(params);
    let mut shell = shell::Shell::new(settings, log, core, registry, mind, stopping, inbox);
    match shell.run() {
        Ok(code) => code,
        Err(shell::SessionFailure::Startup(e)) => cannot_start(&e),
        Err(shell::SessionFailure::Other(e)) => {
            eprintln!("{e}");
            1
        }
    }
}
