//! Times SOR and local Otsu on given files (run by bench/peers/tspfa_speed.py, which compares
//! with Open3D and scikit-image): `tspfa_speed CLOUD K STD_MUL IMAGE RADIUS` prints JSON.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stdout
)]

use std::path::Path;
use std::time::Instant;

use lidarstereo::cloud::{SorParams, SorSemantics, statistical_outlier_removal};
use lidarstereo::image::{AnyImage, local_otsu};

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..n {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(v);
    }
    (best, last.unwrap())
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (cloud, _) = lidarstereo::io::read_cloud(Path::new(&a[1])).unwrap();
    let params = SorParams {
        k: a[2].parse().unwrap(),
        std_mul: a[3].parse().unwrap(),
        passes: 1,
        semantics: SorSemantics::Open3d,
    };
    // More repeats (`SOR_REPEATS`, `OTSU_REPEATS`) make the best time steadier on a shared
    // machine; `OTSU_REPEATS=0` skips local Otsu (its figures are then `null`).
    let repeats = |var: &str, default: usize| {
        std::env::var(var)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (sor_repeats, otsu_repeats) = (repeats("SOR_REPEATS", 3), repeats("OTSU_REPEATS", 5));
    let (sor_s, out) = best_of(sor_repeats, || {
        statistical_outlier_removal(cloud.xyz_m(), &params).unwrap()
    });
    let (otsu_s, sum) = if otsu_repeats == 0 {
        ("null".to_string(), "null".to_string())
    } else {
        let AnyImage::Gray8(gray) = lidarstereo::io::read_image(Path::new(&a[4])).unwrap() else {
            panic!("8-bit gray expected")
        };
        let radius: u32 = a[5].parse().unwrap();
        let (s, t) = best_of(otsu_repeats, || local_otsu(&gray, radius));
        let sum: u64 = t.as_slice().iter().map(|&v| u64::from(v)).sum();
        (s.to_string(), sum.to_string())
    };
    println!(
        "{{\"sor_s\": {sor_s}, \"sor_kept\": {}, \"otsu_s\": {otsu_s}, \"otsu_sum\": {sum}, \"threads\": {}}}",
        out.report.kept,
        rayon::current_num_threads()
    );
}
