//! A bounded mutation fuzzer that runs on stable Rust: inputs are mutated from a corpus seeded
//! with the repository's real files, each one is fed to a parser, and the parser must end in a
//! value or a one-line error, within a time limit and without allocating more than the input
//! justifies.
//!
//! Coverage feedback: a build made with SanitizerCoverage's inline 8-bit counters
//! (`scripts/fuzz.sh` sets the flags) registers every instrumented module's counters with
//! `safethrow::fuzz_counters`; an input that lights a counter bucket never lit before joins the corpus.
//! In a plain build (the test suite's short run) no counters exist and the fuzzer mutates the
//! seeds blindly.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

// ---- allocation accounting -------------------------------------------------------------------

/// The system allocator, counting live bytes and the peak since the last reset.
pub struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                let now = LIVE.fetch_add(new_size - layout.size(), Ordering::Relaxed) + new_size - layout.size();
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

/// Bytes allocated beyond those live when it was reset, at the most.
fn peak_since(reset_live: usize) -> usize {
    PEAK.load(Ordering::Relaxed).saturating_sub(reset_live)
}

fn reset_peak() -> usize {
    let live = LIVE.load(Ordering::Relaxed);
    PEAK.store(live, Ordering::Relaxed);
    live
}

// ---- coverage counters ----------------------------------------------------------------------

/// AFL's hit-count buckets: a counter counts as new coverage when it reaches a new bucket.
fn bucket(hits: u8) -> u8 {
    match hits {
        0 => 0,
        1 => 1,
        2 => 2,
        3 => 4,
        4..=7 => 8,
        8..=15 => 16,
        16..=31 => 32,
        32..=127 => 64,
        _ => 128,
    }
}

/// The buckets every counter has reached so far, over the whole run.
struct Coverage {
    seen: Vec<u8>,
    regions: Vec<(usize, usize)>,
}

impl Coverage {
    fn new() -> Self {
        let regions = safethrow::fuzz_counters::regions();
        let total = regions.iter().map(|(a, b)| b - a).sum();
        Self { seen: vec![0; total], regions }
    }

    fn instrumented(&self) -> bool {
        !self.seen.is_empty()
    }

    fn counters(&self) -> usize {
        self.seen.len()
    }

    fn reached(&self) -> usize {
        self.seen.iter().filter(|&&b| b != 0).count()
    }

    /// Zeroes every counter (before an input).
    fn clear(&self) {
        for &(a, b) in &self.regions {
            // SAFETY: the region is the module's counter array, registered by its constructor.
            unsafe { std::ptr::write_bytes(a as *mut u8, 0, b - a) };
        }
    }

    /// Folds the counters of the input just run into `seen`; true when any bucket was new.
    fn merge(&mut self) -> bool {
        let mut new = false;
        let mut k = 0;
        for &(a, b) in &self.regions {
            // SAFETY: as in `clear`; the counters are plain bytes written by instrumented code.
            let counters = unsafe { std::slice::from_raw_parts(a as *const u8, b - a) };
            for &c in counters {
                let bk = bucket(c);
                if bk & !self.seen[k] != 0 {
                    self.seen[k] |= bk;
                    new = true;
                }
                k += 1;
            }
        }
        new
    }
}

// ---- mutation -------------------------------------------------------------------------------

const INTERESTING_TEXT: &[&str] = &[
    "0", "-1", "1", "-0", "1e308", "-1e308", "1e-320", "NaN", "nan", "inf", "-inf", "18446744073709551615",
    "18446744073709551616", "9223372036854775807", "-9223372036854775808", "4294967296", "0.5", "1e999", "\"\"",
    "null", "true", "false", "[]", "{}", "[[]]", "\"a\"", ",", "\n", "\r\n", "\"", "\\u0000", "\u{feff}", "\u{1F600}", ";", "\t",
];

/// Words and numbers of the seeds (JSON keys, CSV headers, names), reused as tokens.
fn dictionary(seeds: &[Vec<u8>]) -> Vec<Vec<u8>> {
    let mut words = std::collections::BTreeSet::new();
    for s in seeds {
        let text = String::from_utf8_lossy(&s[..s.len().min(64 << 10)]);
        for w in text.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.' || c == '-')) {
            if (2..=40).contains(&w.len()) {
                words.insert(w.to_string());
            }
        }
    }
    let mut out: Vec<Vec<u8>> = words.into_iter().take(2000).map(String::into_bytes).collect();
    out.extend(INTERESTING_TEXT.iter().map(|s| s.as_bytes().to_vec()));
    out
}

fn span(rng: &mut impl Rng, len: usize) -> (usize, usize) {
    let a = rng.gen_range(0..=len);
    let max = (len - a).min(if rng.gen_bool(0.8) { 16 } else { 4096 });
    (a, a + rng.gen_range(0..=max))
}

/// Applies one to eight random edits to `input`; `other` is a second corpus entry to splice in.
fn mutate(input: &mut Vec<u8>, other: &[u8], dict: &[Vec<u8>], max_len: usize, rng: &mut impl Rng) {
    for _ in 0..rng.gen_range(1..=8) {
        let len = input.len();
        match rng.gen_range(0..10) {
            0 if len > 0 => {
                let i = rng.gen_range(0..len);
                input[i] ^= 1 << rng.gen_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.gen_range(0..len);
                input[i] = *[0u8, 0xff, 0x7f, 0x80, b'"', b'{', b'}', b'[', b']', b'-', b'9', b',', b'\n', b':', b'e', b'.'].get(rng.gen_range(0..16)).unwrap_or(&0);
            }
            2 => {
                let (a, b) = span(rng, len);
                input.drain(a..b);
            }
            3 if len > 0 => {
                let (a, b) = span(rng, len);
                let chunk = input[a..b].to_vec();
                let at = rng.gen_range(0..=input.len());
                input.splice(at..at, chunk);
            }
            4 | 5 => {
                let token = &dict[rng.gen_range(0..dict.len())];
                let (a, b) = if rng.gen_bool(0.5) { span(rng, len) } else { let a = rng.gen_range(0..=len); (a, a) };
                input.splice(a..b, token.iter().copied());
            }
            6 => {
                // Replace a number with an extreme one: the edits that break range checks.
                let digits: Vec<usize> = (0..len).filter(|&i| input[i].is_ascii_digit()).collect();
                if let Some(&i) = digits.get(rng.gen_range(0..digits.len().max(1))) {
                    let mut j = i;
                    while j < input.len() && (input[j].is_ascii_digit() || input[j] == b'.' || input[j] == b'e' || input[j] == b'-') {
                        j += 1;
                    }
                    let token = INTERESTING_TEXT[rng.gen_range(0..18)].as_bytes();
                    input.splice(i..j, token.iter().copied());
                }
            }
            7 if !other.is_empty() => {
                let (a, b) = span(rng, other.len());
                let at = rng.gen_range(0..=len);
                let cut = rng.gen_range(at..=len);
                input.splice(at..cut, other[a..b].iter().copied());
            }
            8 if len >= 8 => {
                // Overwrite 1, 2, 4 or 8 bytes with a little-endian extreme (binary headers).
                let w = [1usize, 2, 4, 8][rng.gen_range(0..4)];
                let i = rng.gen_range(0..=len - w);
                let v: u64 = *[0, 1, u64::MAX, u64::MAX / 2, 1 << 40, 1_000_000_000_000, 0x7fff_ffff].get(rng.gen_range(0..7)).unwrap_or(&0);
                input[i..i + w].copy_from_slice(&v.to_le_bytes()[..w]);
            }
            _ => {
                if len > 0 && rng.gen_bool(0.3) {
                    input.truncate(rng.gen_range(0..len));
                } else {
                    let n = rng.gen_range(1..=8);
                    let at = rng.gen_range(0..=len);
                    let bytes: Vec<u8> = (0..n).map(|_| rng.r#gen()).collect();
                    input.splice(at..at, bytes);
                }
            }
        }
        input.truncate(max_len);
    }
}

// ---- running --------------------------------------------------------------------------------

/// What went wrong with one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    Panic(String),
    MultiLineError(String),
    EmptyError,
    Slow(Duration),
    Allocation { bytes: usize, input: usize },
}

impl Finding {
    pub fn kind(&self) -> &'static str {
        match self {
            Finding::Panic(_) => "panic",
            Finding::MultiLineError(_) => "multiline",
            Finding::EmptyError => "empty-error",
            Finding::Slow(_) => "slow",
            Finding::Allocation { .. } => "alloc",
        }
    }
}

#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}

unsafe extern "C" {
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
}

/// CPU time this thread has used (Linux's CLOCK_THREAD_CPUTIME_ID). The time limit counts it,
/// not the wall clock: on a machine shared with a training run a parser can wait for a core for
/// over a second without doing any work, and a parser that loops burns CPU either way.
fn thread_cpu() -> Duration {
    let mut ts = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { clock_gettime(3, &mut ts) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// Limits an input must stay within.
#[derive(Clone, Copy)]
pub struct Limits {
    /// CPU time of the parsing thread.
    pub time: Duration,
    /// Bytes a parser may allocate beyond its input: `fixed + per_input_byte × input length`.
    pub fixed_bytes: usize,
    pub per_input_byte: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self { time: Duration::from_secs(1), fixed_bytes: 64 << 20, per_input_byte: 16 }
    }
}

thread_local! {
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}
static QUIET_HOOK: AtomicBool = AtomicBool::new(false);

/// Panics are caught and recorded with their location, not printed.
fn install_quiet_panic_hook() {
    if !QUIET_HOOK.swap(true, Ordering::SeqCst) {
        std::panic::set_hook(Box::new(|info| {
            let msg = info.payload().downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| info.payload().downcast_ref::<String>().cloned()).unwrap_or_default();
            let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{msg} at {at}")));
        }));
    }
}

/// Runs one input through `parse`, checking every limit.
pub fn run_one(parse: &dyn Fn(&[u8]) -> anyhow::Result<()>, input: &[u8], limits: Limits) -> Option<Finding> {
    install_quiet_panic_hook();
    let base = reset_peak();
    let started = thread_cpu();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse(input)));
    let took = thread_cpu().saturating_sub(started);
    let allocated = peak_since(base);
    match result {
        Err(_) => return Some(Finding::Panic(LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_default())),
        Ok(Err(e)) => {
            let text = format!("{e:#}");
            if text.trim().is_empty() {
                return Some(Finding::EmptyError);
            }
            if text.contains('\n') {
                return Some(Finding::MultiLineError(text));
            }
        }
        Ok(Ok(())) => {}
    }
    if took > limits.time {
        return Some(Finding::Slow(took));
    }
    if allocated > limits.fixed_bytes + limits.per_input_byte * input.len() {
        return Some(Finding::Allocation { bytes: allocated, input: input.len() });
    }
    None
}

/// The input being run and since when, for the watchdog.
static RUNNING: Mutex<Option<(String, Instant, Vec<u8>)>> = Mutex::new(None);

/// A thread that saves the running input to `dir` and aborts the process when one input has run
/// for `after`: a parser that never returns would otherwise hang the suite with no trace.
pub fn start_watchdog(dir: std::path::PathBuf, after: Duration) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let Ok(guard) = RUNNING.lock() else { return };
            if let Some((target, since, input)) = guard.as_ref()
                && since.elapsed() > after
            {
                let _ = std::fs::create_dir_all(&dir);
                let path = dir.join(format!("{target}-hang.bin"));
                let _ = std::fs::write(&path, input);
                eprintln!("fuzz: {target}: an input ran for over {} s; saved to {}", after.as_secs(), path.display());
                std::process::abort();
            }
        }
    });
}

fn watched(target: &str, input: &[u8], parse: &dyn Fn(&[u8]) -> anyhow::Result<()>, limits: Limits) -> Option<Finding> {
    if let Ok(mut g) = RUNNING.lock() {
        *g = Some((target.to_string(), Instant::now(), input.to_vec()));
    }
    let f = run_one(parse, input, limits);
    if let Ok(mut g) = RUNNING.lock() {
        *g = None;
    }
    f
}

/// What a campaign on one target did.
pub struct Report {
    pub target: String,
    pub executions: u64,
    pub corpus: usize,
    pub counters: usize,
    pub reached: usize,
    pub findings: Vec<(Finding, Vec<u8>)>,
    pub seconds: f64,
    /// The inputs kept for new coverage (the seeds first).
    pub inputs: Vec<Vec<u8>>,
}

impl Report {
    pub fn line(&self) -> String {
        let cov = if self.counters > 0 { format!("{} of {} coverage counters reached", self.reached, self.counters) } else { "not instrumented (blind mutation)".into() };
        format!(
            "{:<14} {:>9} inputs in {:>6.1} s ({:>7.0}/s), corpus {:>5}, {cov}, {} findings",
            self.target,
            self.executions,
            self.seconds,
            self.executions as f64 / self.seconds.max(1e-9),
            self.corpus,
            self.findings.len()
        )
    }
}

/// Fuzzes `parse` for `budget`, starting from `seeds`. Each distinct finding (kind and, for a
/// panic, its location) is kept once, with the smallest input seen for it.
pub fn campaign(target: &str, parse: &dyn Fn(&[u8]) -> anyhow::Result<()>, seeds: Vec<Vec<u8>>, budget: Duration, limits: Limits, seed: u64) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dict = dictionary(&seeds);
    let max_len = seeds.iter().map(Vec::len).max().unwrap_or(0).saturating_mul(2).clamp(4096, 16 << 20);
    let mut cov = Coverage::new();
    let mut corpus: Vec<Vec<u8>> = Vec::new();
    let mut findings: Vec<(Finding, Vec<u8>)> = Vec::new();
    let mut executions = 0u64;
    let started = Instant::now();
    let note = |f: Finding, input: &[u8], findings: &mut Vec<(Finding, Vec<u8>)>| {
        let key = |f: &Finding| match f {
            Finding::Panic(m) => format!("panic {}", m.rsplit(" at ").next().unwrap_or("")),
            other => other.kind().to_string(),
        };
        match findings.iter_mut().find(|(g, _)| key(g) == key(&f)) {
            Some((_, kept)) if kept.len() > input.len() => *kept = input.to_vec(),
            Some(_) => {}
            None => findings.push((f, input.to_vec())),
        }
    };
    for s in seeds.iter().chain(std::iter::once(&Vec::new())) {
        cov.clear();
        if let Some(f) = watched(target, s, parse, limits) {
            note(f, s, &mut findings);
        }
        executions += 1;
        cov.merge();
        corpus.push(s.clone());
    }
    while started.elapsed() < budget {
        let mut input = corpus[rng.gen_range(0..corpus.len())].clone();
        let other = &corpus[rng.gen_range(0..corpus.len())];
        mutate(&mut input, other, &dict, max_len, &mut rng);
        cov.clear();
        let finding = watched(target, &input, parse, limits);
        executions += 1;
        let new = cov.instrumented() && cov.merge();
        if let Some(f) = finding {
            note(f, &input, &mut findings);
        } else if new {
            corpus.push(input);
        }
    }
    Report {
        target: target.to_string(),
        executions,
        corpus: corpus.len(),
        inputs: corpus,
        counters: cov.counters(),
        reached: cov.reached(),
        findings,
        seconds: started.elapsed().as_secs_f64(),
    }
}
