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
    // More repeats (`SOR_REPEATS`) make the best time steadier on a shared machine.
    let repeats = std::env::var("SOR_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let (sor_s, out) = best_of(repeats, || {
        statistical_outlier_removal(cloud.xyz_m(), &params).unwrap()
    });
    let AnyImage::Gray8(gray) = lidarstereo::io::read_image(Path::new(&a[4])).unwrap() else {
        panic!("8-bit gray expected")
    };
    let radius: u32 = a[5].parse().unwrap();
    let (otsu_s, t) = best_of(5, || local_otsu(&gray, radius));
    let sum: u64 = t.as_slice().iter().map(|&v| u64::from(v)).sum();
    println!(
        "{{\"sor_s\": {sor_s}, \"sor_kept\": {}, \"otsu_s\": {otsu_s}, \"otsu_sum\": {sum}, \"threads\": {}}}",
        out.report.kept,
        rayon::current_num_threads()
    );
}
