//! Which CPUs a thread, and the EnergyPlus it spawns, may run on.
//!
//! A BCVTB exchange is a ping-pong between two processes: EnergyPlus writes
//! a line and blocks, Octopus answers. On some (virtual) machines waking a
//! thread on another CPU costs far more than a switch on the same one, and
//! then keeping both on one CPU makes the exchange several times faster;
//! elsewhere it changes nothing. [`probe`] measures which machine this is.

use std::io;
use std::time::{Duration, Instant};

/// The CPUs this thread may run on now, in order.
pub fn allowed_cpus() -> Vec<usize> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: a zeroed cpu_set_t is an empty set; sched_getaffinity fills it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0 {
                return (0..libc::CPU_SETSIZE as usize).filter(|&cpu| libc::CPU_ISSET(cpu, &set)).collect();
            }
        }
    }
    (0..std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).collect()
}

/// Keeps the calling thread (and what it spawns from now on) on `cpus`.
pub fn pin_current_thread_to(cpus: &[usize]) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: as above; sched_setaffinity reads the set.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for &cpu in cpus {
                libc::CPU_SET(cpu, &mut set);
            }
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(io::Error::last_os_error());
            }
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = cpus;
        Err(io::Error::new(io::ErrorKind::Unsupported, "pinning is implemented for Linux only"))
    }
}

/// Lets the calling thread run on any CPU the process may use (a full
/// mask, which the kernel cuts to those). Allocates nothing: safe between
/// fork and exec.
pub fn unpin_current_thread() -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: a zeroed cpu_set_t filled by CPU_SET; sched_setaffinity reads it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for cpu in 0..libc::CPU_SETSIZE as usize {
                libc::CPU_SET(cpu, &mut set);
            }
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(io::Error::last_os_error());
            }
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    Err(io::Error::new(io::ErrorKind::Unsupported, "pinning is implemented for Linux only"))
}

/// Keeps the calling thread on one CPU.
pub fn pin_current_thread(cpu: usize) -> io::Result<()> {
    pin_current_thread_to(&[cpu])
}

/// Round trips between two threads, on one CPU and on two.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    pub same_cpu: Duration,
    pub across_cpus: Duration,
}

impl Probe {
    /// Whether keeping an exchange's two ends on one CPU pays: a round trip
    /// across CPUs at least 1.5 times one on the same CPU.
    pub fn pinning_helps(&self) -> bool {
        2 * self.across_cpus.as_nanos() >= 3 * self.same_cpu.as_nanos()
    }
}

/// Times a channel ping-pong between this thread and a helper, both on `a`,
/// then on `a` and `b` (the median of 31 round trips each); a millisecond
/// or two, paid by every process that runs EnergyPlus. None where threads cannot be pinned.
pub fn probe(a: usize, b: usize) -> Option<Probe> {
    let before = allowed_cpus();
    let same = ping_pong(a, a);
    let across = ping_pong(a, b);
    let _ = pin_current_thread_to(&before);
    Some(Probe { same_cpu: same?, across_cpus: across? })
}

fn ping_pong(here: usize, there: usize) -> Option<Duration> {
    use std::sync::mpsc::sync_channel;
    const ROUNDS: usize = 31;
    pin_current_thread(here).ok()?;
    let (to_helper, from_main) = sync_channel::<u8>(0);
    let (to_main, from_helper) = sync_channel::<u8>(0);
    let helper = std::thread::spawn(move || {
        pin_current_thread(there).ok()?;
        while let Ok(byte) = from_main.recv() {
            if to_main.send(byte).is_err() {
                break;
            }
        }
        Some(())
    });
    let mut times = Vec::with_capacity(ROUNDS);
    for round in 0..ROUNDS {
        let start = Instant::now();
        if to_helper.send(round as u8).is_err() || from_helper.recv().is_err() {
            return None;
        }
        times.push(start.elapsed());
    }
    drop(to_helper);
    helper.join().ok()??;
    times.sort();
    Some(times[ROUNDS / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinned_thread_runs_where_it_was_put_and_what_it_spawns_follows() {
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty());
        let last = *cpus.last().unwrap();
        std::thread::spawn(move || {
            pin_current_thread(last).unwrap();
            assert_eq!(allowed_cpus(), [last]);
            let child = std::thread::spawn(allowed_cpus).join().unwrap();
            assert_eq!(child, [last], "threads (and processes) spawned later inherit the set");
        })
        .join()
        .unwrap();
    }

    #[test]
    fn the_probe_leaves_the_thread_as_it_found_it() {
        let cpus = allowed_cpus();
        let (a, b) = (cpus[0], *cpus.last().unwrap());
        std::thread::spawn(move || {
            let before = allowed_cpus();
            let probe = probe(a, b).expect("linux threads can be pinned");
            assert!(probe.same_cpu > Duration::ZERO && probe.across_cpus > Duration::ZERO);
            assert_eq!(allowed_cpus(), before);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn pinning_helps_only_when_crossing_cpus_costs_half_as_much_again() {
        let micros =
            |same, across| Probe { same_cpu: Duration::from_micros(same), across_cpus: Duration::from_micros(across) };
        let cases = [(micros(10, 40), true), (micros(10, 15), true), (micros(10, 14), false), (micros(10, 8), false)];
        for (probe, helps) in cases {
            assert_eq!(probe.pinning_helps(), helps, "{probe:?}");
        }
    }
}
