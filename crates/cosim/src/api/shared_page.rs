//! The exchange between the parent and its worker, in a page of shared
//! memory: a memfd that the worker inherits as [`WORKER_FD`], a turn
//! counter for each direction, and a futex on each counter to sleep on.
//!
//! Why not the pipes this replaced: a zone step's exchange through them was
//! four system calls and two context switches, about 16 µs a step on the
//! 2-CPU VM this was measured on (a January's session 0.168 s against 0.12
//! s with EnergyPlus in-process). Here an end that has a CPU of its own
//! spins while the other computes ([`Waiting::Spin`]), so a step's waiting
//! is a cache line crossing CPUs and no system call; ends that share one
//! CPU sleep at once ([`Waiting::Sleep`]), since a spinning end would only
//! keep the other from running.
//!
//! Each direction has its counter and a "sleeping" flag. The sender writes
//! the frame, bumps the counter and wakes the futex only if the receiver
//! said it sleeps; the receiver says so before its last look at the
//! counter. Both in sequentially consistent order, so one of the two sees
//! the other's write and no wake-up is lost (and `FUTEX_WAIT` itself
//! returns at once if the counter moved). Frame values are atomics read
//! and written relaxed: the counter's release and acquire order them.

use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The worker's file descriptor for the shared page.
pub const WORKER_FD: RawFd = 3;

/// How an end waits for the other's turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waiting {
    /// Sleep on the futex at once: for two ends on one CPU.
    Sleep,
    /// Spin up to this long, then sleep: for ends on CPUs of their own,
    /// where waking a sleeper on the other CPU costs tens of µs.
    Spin(Duration),
}

impl Waiting {
    /// How long to spin before sleeping.
    fn spin(self) -> Duration {
        match self {
            Waiting::Sleep => Duration::ZERO,
            Waiting::Spin(spin) => spin,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Waiting::Sleep => "sleep",
            Waiting::Spin(_) => "spin",
        }
    }
}

/// What the worker sent.
#[derive(Debug, Clone, PartialEq)]
pub enum FromWorker {
    /// An exchange: the outputs at `time`, in `Shared::outputs`; the parent
    /// answers with the inputs.
    Step { time: f64 },
    /// `energyplus()` returned this code, `clean` if nothing stopped the
    /// run (a callback's error, the parent); nothing follows.
    Finished { code: i32, clean: bool },
}

/// Why a wait ended without the other end's turn.
#[derive(Debug, Clone, PartialEq)]
pub enum Waited<E> {
    /// Nothing within the patience given.
    Timeout,
    /// The caller's own check said to stop waiting.
    GaveUp(E),
}

const STEP: u64 = 1;
const FINISHED: u64 = 2;
const ANSWER: u64 = 1;
const STOP: u64 = 0;

/// How long a sleeping end sleeps before it looks again (at the clock, and
/// whether the other end is still there).
const SLICE: Duration = Duration::from_millis(10);

/// One end's view of the shared page.
pub struct Shared {
    base: NonNull<AtomicU64>,
    words: usize,
    outputs: usize,
    inputs: usize,
    /// The other end's counter as last seen.
    seen: u32,
}

// SAFETY: the mapping is shared memory reached through atomics only.
unsafe impl Send for Shared {}

/// Word offsets: each counter and its flag on a cache line of its own.
const WORKER_TURN: usize = 0;
const PARENT_TURN: usize = 8;
const FRAME: usize = 16;
/// A frame's kind, time, code and clean flag, before its outputs.
const HEADER: usize = 4;

impl Shared {
    fn words_for(outputs: usize, inputs: usize) -> usize {
        FRAME + HEADER + outputs + 1 + inputs
    }

    /// The parent's end: a new page for `outputs` and `inputs`, and the
    /// file descriptor to hand to the worker (closed on exec unless moved
    /// to [`WORKER_FD`]).
    pub fn create(outputs: usize, inputs: usize) -> io::Result<(Shared, OwnedFd)> {
        // SAFETY: a NUL-terminated name; the result is checked.
        let fd = unsafe { libc::memfd_create(c"octopus-exchange".as_ptr(), libc::MFD_CLOEXEC) };
        if fd < 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: a descriptor just made and owned by nothing else.
        let fd = unsafe { OwnedFd::from_raw_fd(fd) };
        let bytes = Shared::words_for(outputs, inputs) * 8;
        // SAFETY: a memfd of ours.
        if unsafe { libc::ftruncate(fd.as_raw_fd(), bytes as libc::off_t) } != 0 {
            return Err(io::Error::last_os_error());
        }
        Ok((Shared::map(fd.as_raw_fd(), outputs, inputs)?, fd))
    }

    /// The worker's end, on the descriptor it inherited.
    pub fn open(fd: RawFd, outputs: usize, inputs: usize) -> io::Result<Shared> {
        let mut stat = std::mem::MaybeUninit::<libc::stat>::uninit();
        // SAFETY: fstat fills `stat` or fails.
        if unsafe { libc::fstat(fd, stat.as_mut_ptr()) } != 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: filled by a successful fstat.
        let size = unsafe { stat.assume_init() }.st_size as usize;
        if size != Shared::words_for(outputs, inputs) * 8 {
            let message = format!("the shared page has {size} bytes, not the {outputs} outputs' and {inputs} inputs'");
            return Err(io::Error::new(io::ErrorKind::InvalidData, message));
        }
        Shared::map(fd, outputs, inputs)
    }

    fn map(fd: RawFd, outputs: usize, inputs: usize) -> io::Result<Shared> {
        let words = Shared::words_for(outputs, inputs);
        // SAFETY: a shared mapping of a file at least this long; checked.
        let base = unsafe {
            libc::mmap(std::ptr::null_mut(), words * 8, libc::PROT_READ | libc::PROT_WRITE, libc::MAP_SHARED, fd, 0)
        };
        if base == libc::MAP_FAILED {
            return Err(io::Error::last_os_error());
        }
        let base = NonNull::new(base.cast::<AtomicU64>()).expect("mmap gives no null on success");
        Ok(Shared { base, words, outputs, inputs, seen: 0 })
    }

    fn word(&self, index: usize) -> &AtomicU64 {
        assert!(index < self.words);
        // SAFETY: in the mapping, which lives as long as `self`; page-aligned, so 8-aligned.
        unsafe { &*self.base.as_ptr().add(index) }
    }

    /// A counter (the low half of its word) and its "sleeping" flag (the next word's low half).
    fn turn(&self, at: usize) -> (&AtomicU32, &AtomicU32) {
        // SAFETY: an AtomicU64 holds an AtomicU32's bytes at its start, with
        // room and alignment for it; only ever reached as an AtomicU32.
        let half = |word: &AtomicU64| unsafe { &*(word as *const AtomicU64).cast::<AtomicU32>() };
        (half(self.word(at)), half(self.word(at + 1)))
    }

    fn put(&self, index: usize, value: f64) {
        self.word(index).store(value.to_bits(), Ordering::Relaxed);
    }

    fn get(&self, index: usize) -> f64 {
        f64::from_bits(self.word(index).load(Ordering::Relaxed))
    }

    fn answer_at(&self) -> usize {
        FRAME + HEADER + self.outputs
    }

    // The worker's side.

    /// Sends a step's outputs at `time`.
    pub fn send_step(&mut self, time: f64, outputs: &[f64]) {
        assert_eq!(outputs.len(), self.outputs);
        self.word(FRAME).store(STEP, Ordering::Relaxed);
        self.put(FRAME + 1, time);
        for (i, &value) in outputs.iter().enumerate() {
            self.put(FRAME + HEADER + i, value);
        }
        self.publish(WORKER_TURN);
    }

    /// Sends `energyplus()`'s code and whether the run went unstopped: the last frame.
    pub fn send_finished(&mut self, code: i32, clean: bool) {
        self.word(FRAME).store(FINISHED, Ordering::Relaxed);
        self.word(FRAME + 2).store(code as i64 as u64, Ordering::Relaxed);
        self.word(FRAME + 3).store(clean as u64, Ordering::Relaxed);
        self.publish(WORKER_TURN);
    }

    /// Waits for the parent's answer: the inputs (true) or a stop (false).
    pub fn wait_answer<E>(
        &mut self,
        waiting: Waiting,
        inputs: &mut [f64],
        give_up: impl FnMut() -> Option<E>,
    ) -> Result<bool, Waited<E>> {
        self.wait(PARENT_TURN, waiting, None, give_up)?;
        let at = self.answer_at();
        if self.word(at).load(Ordering::Relaxed) == STOP {
            return Ok(false);
        }
        for (i, input) in inputs.iter_mut().enumerate() {
            *input = self.get(at + 1 + i);
        }
        Ok(true)
    }

    // The parent's side.

    /// Waits for the worker's next frame, until `deadline`; `give_up` is
    /// asked while sleeping (is the worker still there?).
    pub fn wait_frame<E>(
        &mut self,
        waiting: Waiting,
        deadline: Instant,
        give_up: impl FnMut() -> Option<E>,
    ) -> Result<FromWorker, Waited<E>> {
        self.wait(WORKER_TURN, waiting, Some(deadline), give_up)?;
        match self.word(FRAME).load(Ordering::Relaxed) {
            FINISHED => Ok(FromWorker::Finished {
                code: self.word(FRAME + 2).load(Ordering::Relaxed) as i64 as i32,
                clean: self.word(FRAME + 3).load(Ordering::Relaxed) != 0,
            }),
            _ => Ok(FromWorker::Step { time: self.get(FRAME + 1) }),
        }
    }

    /// The last step's outputs.
    pub fn outputs(&self, into: &mut Vec<f64>) {
        into.clear();
        into.extend((0..self.outputs).map(|i| self.get(FRAME + HEADER + i)));
    }

    /// Answers the last step with `inputs`, or stops the run with `None`.
    pub fn answer(&mut self, inputs: Option<&[f64]>) {
        let at = self.answer_at();
        match inputs {
            Some(inputs) => {
                assert_eq!(inputs.len(), self.inputs);
                self.word(at).store(ANSWER, Ordering::Relaxed);
                for (i, &value) in inputs.iter().enumerate() {
                    self.put(at + 1 + i, value);
                }
            }
            None => self.word(at).store(STOP, Ordering::Relaxed),
        }
        self.publish(PARENT_TURN);
    }

    fn publish(&self, at: usize) {
        let (turn, sleeping) = self.turn(at);
        turn.fetch_add(1, Ordering::SeqCst);
        if sleeping.load(Ordering::SeqCst) != 0 {
            futex_wake(turn);
        }
    }

    /// Waits until the counter at `at` moves past the value last seen.
    fn wait<E>(
        &mut self,
        at: usize,
        waiting: Waiting,
        deadline: Option<Instant>,
        mut give_up: impl FnMut() -> Option<E>,
    ) -> Result<(), Waited<E>> {
        let (turn, sleeping) = self.turn(at);
        let seen = self.seen;
        let moved = |now: u32| now != seen;
        let spin = waiting.spin();
        if !spin.is_zero() {
            let started = Instant::now();
            'spin: loop {
                for _ in 0..64 {
                    if moved(turn.load(Ordering::Acquire)) {
                        break 'spin;
                    }
                    std::hint::spin_loop();
                }
                if started.elapsed() >= spin {
                    break;
                }
            }
        }
        loop {
            if moved(turn.load(Ordering::Acquire)) {
                break;
            }
            sleeping.store(1, Ordering::SeqCst);
            if !moved(turn.load(Ordering::SeqCst)) {
                let slice = deadline.map_or(SLICE, |d| d.saturating_duration_since(Instant::now()).min(SLICE));
                futex_wait(turn, seen, slice);
            }
            sleeping.store(0, Ordering::Relaxed);
            if moved(turn.load(Ordering::Acquire)) {
                break;
            }
            if let Some(why) = give_up() {
                return Err(Waited::GaveUp(why));
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Err(Waited::Timeout);
            }
        }
        self.seen = seen.wrapping_add(1);
        Ok(())
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `map`, unmapped once.
        unsafe { libc::munmap(self.base.as_ptr().cast(), self.words * 8) };
    }
}

/// Sleeps while `word` holds `expected`, at most `timeout` (the kernel
/// returns at once if it no longer does). Not the private futex: the two
/// ends are two processes.
fn futex_wait(word: &AtomicU32, expected: u32, timeout: Duration) {
    let timeout = libc::timespec { tv_sec: timeout.as_secs() as libc::time_t, tv_nsec: timeout.subsec_nanos() as _ };
    // SAFETY: a futex word in shared memory that outlives the call.
    unsafe {
        libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAIT, expected, &timeout as *const libc::timespec)
    };
}

fn futex_wake(word: &AtomicU32) {
    // SAFETY: as above.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, 1) };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both ends in one process, on the same page mapped twice.
    fn ends(outputs: usize, inputs: usize) -> (Shared, Shared) {
        let (parent, fd) = Shared::create(outputs, inputs).unwrap();
        let worker = Shared::open(fd.as_raw_fd(), outputs, inputs).unwrap();
        (parent, worker)
    }

    fn never() -> Option<()> {
        None
    }

    #[test]
    fn steps_answers_and_the_end_go_across_whichever_way_the_ends_wait() {
        for waiting in
            [Waiting::Sleep, Waiting::Spin(Duration::from_millis(5)), Waiting::Spin(Duration::from_micros(1))]
        {
            let (mut parent, mut worker) = ends(3, 2);
            let far = Instant::now() + Duration::from_secs(20);
            let worker = std::thread::spawn(move || {
                let mut inputs = [0.0; 2];
                let mut seen = Vec::new();
                for step in 0..1000 {
                    worker.send_step(step as f64 * 900.0, &[step as f64, -1.5, f64::MAX]);
                    assert!(worker.wait_answer(waiting, &mut inputs, never).unwrap());
                    seen.push(inputs);
                }
                worker.send_finished(-3, false);
                seen
            });
            let mut outputs = Vec::new();
            for step in 0..1000 {
                assert_eq!(parent.wait_frame(waiting, far, never), Ok(FromWorker::Step { time: step as f64 * 900.0 }));
                parent.outputs(&mut outputs);
                assert_eq!(outputs, [step as f64, -1.5, f64::MAX]);
                parent.answer(Some(&[outputs[0] * 2.0, 21.5]));
            }
            assert_eq!(parent.wait_frame(waiting, far, never), Ok(FromWorker::Finished { code: -3, clean: false }));
            let seen = worker.join().unwrap();
            assert!(seen.iter().enumerate().all(|(step, answer)| *answer == [step as f64 * 2.0, 21.5]), "{waiting:?}");
        }
    }

    #[test]
    fn a_stop_reaches_the_worker_as_no_answer() {
        let (mut parent, mut worker) = ends(1, 1);
        worker.send_step(0.0, &[1.0]);
        parent.wait_frame(Waiting::Sleep, Instant::now() + Duration::from_secs(5), never).unwrap();
        parent.answer(None);
        let mut inputs = [7.0];
        assert_eq!(worker.wait_answer(Waiting::Sleep, &mut inputs, never), Ok(false));
        assert_eq!(inputs, [7.0], "a stop sets no input");
    }

    #[test]
    fn a_silent_worker_is_a_timeout_and_a_gone_one_is_what_the_check_says() {
        let (mut parent, _worker) = ends(1, 1);
        let soon = Instant::now() + Duration::from_millis(30);
        assert_eq!(parent.wait_frame(Waiting::Spin(Duration::from_millis(1)), soon, never), Err(Waited::Timeout));
        let far = Instant::now() + Duration::from_secs(20);
        let mut asked = 0;
        let gone = parent.wait_frame(Waiting::Sleep, far, || {
            asked += 1;
            (asked == 3).then_some("the worker exited")
        });
        assert_eq!(gone, Err(Waited::GaveUp("the worker exited")));
    }

    #[test]
    fn a_page_of_another_size_is_refused() {
        let (_parent, fd) = Shared::create(22, 5).unwrap();
        let error = Shared::open(fd.as_raw_fd(), 21, 5).err().expect("refused");
        assert!(error.to_string().contains("21 outputs"), "{error}");
    }
}
