//! Times RVD + centroid passes on the benchmark sphere and reports memory:
//! `cargo run --release --example pass -p meniscus-rvd -- SEEDS [THREADS] [REPEATS]`.
//! Prints each pass's phases, then the process's resident memory before the first pass and
//! its peak (VmHWM, Linux) after the last.
#![allow(clippy::print_stdout)]

use meniscus_rvd::RvdConfig;
use meniscus_rvd::bench::{benchmark_surface, icosphere_surface, sphere_seeds, time_cvt_pass};

fn status_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// FNV-1a over the bits of every cell's moments: equal fingerprints mean the same results,
/// bit for bit (to compare builds of the kernel).
fn fingerprint(cvt: &meniscus_rvd::CvtMoments<3>) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for cell in &cvt.cells {
        for x in [cell.mass, cell.energy].iter().chain(&cell.moment) {
            for byte in x.to_bits().to_le_bytes() {
                hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    hash
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(10_000, |s| s.parse().unwrap());
    let threads: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let reps: usize = args.get(3).map_or(5, |s| s.parse().unwrap());
    // FREQ=f runs on a smaller icosphere (profiling).
    let surface = match std::env::var("FREQ").ok().and_then(|f| f.parse().ok()) {
        Some(f) => icosphere_surface(f),
        None => benchmark_surface(),
    };
    let seeds = sphere_seeds(n, 42);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    // Generating the surface peaked higher than what stays resident: reset the peak (Linux)
    // so that the figure below is the passes'.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let before = status_kib("VmRSS:");
    // NEIGHBOURS=k overrides the neighbour-list length (tuning).
    let mut config = RvdConfig::default();
    if let Some(k) = std::env::var("NEIGHBOURS")
        .ok()
        .and_then(|k| k.parse().ok())
    {
        config.neighbours = k;
    }
    if let Some(b) = std::env::var("LEAF").ok().and_then(|k| k.parse().ok()) {
        config.seeds_per_leaf = b;
    }
    let mut times = Vec::new();
    pool.install(|| {
        for _ in 0..reps {
            let (cvt, t) = time_cvt_pass(&surface, &seeds, &config).unwrap();
            println!(
                "seeds {n} threads {threads}: neighbours {:.1} ms, diagram {:.1} ms, total {:.1} ms (mass {:.12}, fingerprint {:016x})",
                t.neighbour_search.as_secs_f64() * 1e3,
                t.diagram.as_secs_f64() * 1e3,
                t.total().as_secs_f64() * 1e3,
                cvt.total_mass(),
                fingerprint(&cvt)
            );
            times.push(t.total().as_secs_f64());
        }
    });
    // COMBINATORICS=1 also times the stored diagram and its combinatorics (what the
    // conformation check and the dual read).
    if std::env::var("COMBINATORICS").is_ok() {
        pool.install(|| {
            for _ in 0..reps {
                let start = std::time::Instant::now();
                let rvd = meniscus_rvd::RestrictedVoronoi::new(&surface, &seeds, &config).unwrap();
                let diagram = rvd.diagram();
                let stored = std::time::Instant::now();
                let comb = diagram.combinatorics();
                let done = std::time::Instant::now();
                println!(
                    "stored diagram {:.1} ms ({} pieces), combinatorics {:.1} ms ({} components, {} edges, {} dual triangles)",
                    (stored - start).as_secs_f64() * 1e3,
                    diagram.piece_count(),
                    (done - stored).as_secs_f64() * 1e3,
                    comb.components.len(),
                    comb.edges.len(),
                    comb.dual_triangles.len()
                );
            }
        });
    }
    times.sort_by(f64::total_cmp);
    let peak = status_kib("VmHWM:");
    println!(
        "median {:.1} ms, fastest {:.1} ms; RSS before {} KiB, peak {} KiB, pass peak over base {:.1} bytes/seed",
        times[times.len() / 2] * 1e3,
        times[0] * 1e3,
        before,
        peak,
        (peak.saturating_sub(before) * 1024) as f64 / n as f64
    );
}
