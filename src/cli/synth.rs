//! `lidarstereo synth field|calib`: synthetic captures with exact truth (layout in
//! [`lidarstereo::synth::writer`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};

use super::output;
use lidarstereo::camera::Rig;
use lidarstereo::io::{self, PcdEncoding, Provenance};
use lidarstereo::synth::board_holder::Holder;
use lidarstereo::synth::calib_room::Room;
use lidarstereo::synth::calib_scene::{CalibOptions, write_calib_view};
use lidarstereo::synth::rig_size::rig_for_render;
use lidarstereo::synth::ring_presets::LidarModel;
use lidarstereo::synth::writer::{
    WriteOptions, prepare_out_dir, write_field_capture, write_rig_file,
};
use lidarstereo::synth::{
    Effects, FieldOptions, RenderConfig, Supersample, build_orchard, render_field_capture,
};

/// `lidarstereo synth …`
#[derive(Debug, Subcommand)]
pub enum SynthCommand {
    /// Field captures: a pergola kiwifruit canopy seen from below, stereo pair + LiDAR scan +
    /// truth (depth, disparity, labels, fruit positions, sky mask) per capture.
    ///
    /// Example: lidarstereo synth field --out data-samples/orchard --captures 3 --seed 1
    Field(FieldArgs),
    /// Calibration captures: a checkerboard at random poses, with exact corners and poses.
    ///
    /// Example: lidarstereo synth calib --out data-samples/calib --views 12
    Calib(CalibArgs),
}

/// Flags shared by both verbs.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// Output directory (must be empty or absent unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed: the same seed gives byte-identical files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The rig to render with (the true rig, written to OUT/rig.json) [default: the built-in
    /// ZED 2i + Mid-70 rig, the repository's calib/zed2i-mid70.json].
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Image width; the rig's intrinsics are scaled (with --height-px).
    #[arg(long, requires = "height_px")]
    pub width_px: Option<u32>,
    /// Image height.
    #[arg(long, requires = "width_px")]
    pub height_px: Option<u32>,
    /// No camera sensor noise and no LiDAR range noise.
    #[arg(long)]
    pub no_noise: bool,
    /// No LiDAR mixed-pixel tailing at depth edges.
    #[arg(long)]
    pub no_tailing: bool,
    /// No wind (leaves and fruit stay still during the LiDAR window).
    #[arg(long)]
    pub no_wind: bool,
    /// LiDAR integration window, seconds [default: 3 for the rosette; one 0.1 s turn for
    /// `synth calib --lidar vlp16|ouster64`, whose window is rounded to whole turns].
    #[arg(long)]
    pub window_s: Option<f64>,
    /// Anti-aliasing: `quincunx` (centre + shared corners, about 2 rays per pixel; the field
    /// default) or N for an N×N grid per pixel (1..=8; the calib default is 3).
    #[arg(long, value_parser = parse_supersample)]
    pub supersample: Option<Supersample>,
    /// Exposure difference of the right camera: its gain is 1 + this (0.2: 20 % brighter,
    /// -0.2: 20 % darker).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure_diff: f64,
    /// Blur: each pixel's sampling footprint is widened by this many pixels on each side (needs
    /// a grid --supersample; defaults: field 0, calib 0.6).
    #[arg(long)]
    pub blur_px: Option<f64>,
    /// Encoding of cloud.pcd: binary (default), binary_compressed (LZF, about half the size)
    /// or ascii.
    #[arg(long, default_value = "binary", value_parser = parse_pcd_encoding)]
    pub pcd_encoding: PcdEncoding,
    /// Leave out the dense truth (depth.pfm, disparity*.pfm, instances.png): for compact
    /// calibration sets that need only the corners and poses.
    #[arg(long)]
    pub no_dense_truth: bool,
    /// --force (write into a non-empty --out; files of the same names are replaced), --quiet.
    #[command(flatten)]
    pub output: super::flags::WriteFlags,
}

/// A PCD `DATA` word.
fn parse_pcd_encoding(s: &str) -> Result<PcdEncoding, String> {
    match s {
        "binary" => Ok(PcdEncoding::Binary),
        "binary_compressed" => Ok(PcdEncoding::BinaryCompressed),
        "ascii" => Ok(PcdEncoding::Ascii),
        _ => Err(format!(
            "expected binary, binary_compressed or ascii, got `{s}`"
        )),
    }
}

/// `quincunx` or a grid size.
fn parse_supersample(s: &str) -> Result<Supersample, String> {
    if s.eq_ignore_ascii_case("quincunx") {
        return Ok(Supersample::Quincunx);
    }
    match s.parse::<u32>() {
        Ok(n) if (1..=8).contains(&n) => Ok(Supersample::Grid(n)),
        _ => Err(format!("expected `quincunx` or 1..=8, got `{s}`")),
    }
}

impl CommonArgs {
    fn effects(&self) -> Effects {
        Effects {
            noise: !self.no_noise,
            tailing: !self.no_tailing,
            wind: !self.no_wind,
        }
    }

    fn files(&self) -> WriteOptions {
        WriteOptions {
            pcd: self.pcd_encoding,
            dense_truth: !self.no_dense_truth,
        }
    }

    /// The rendering flags over a verb's defaults.
    fn apply_render(&self, render: &mut RenderConfig) -> anyhow::Result<()> {
        if let Some(s) = self.supersample {
            render.supersample = s;
        }
        if let Some(b) = self.blur_px {
            anyhow::ensure!(b.is_finite() && b >= 0.0, "--blur-px must be ≥ 0, got {b}");
            render.blur_px = b;
        }
        anyhow::ensure!(
            self.exposure_diff.is_finite() && self.exposure_diff > -1.0,
            "--exposure-diff must be > -1 (a positive right gain), got {}",
            self.exposure_diff
        );
        render.right_exposure_gain = 1.0 + self.exposure_diff;
        Ok(())
    }
}

/// Arguments of `synth field`.
#[derive(Debug, Args)]
pub struct FieldArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Number of captures (along the row, 0.5 m apart).
    #[arg(long, default_value_t = 3)]
    pub captures: u32,
}

/// Arguments of `synth calib`.
#[derive(Debug, Args)]
pub struct CalibArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Number of board poses.
    #[arg(long, default_value_t = 12)]
    pub views: u32,
    /// The board [default: the built-in 8×5-square, 80 mm checkerboard, the repository's
    /// calib/boards/checker-8x5-80mm.json]. A board file without a backing size
    /// (board_width_m, board_height_m) is rendered on a backing of the pattern plus one square
    /// of margin each side.
    #[arg(long)]
    pub board: Option<PathBuf>,
    /// The LiDAR: `mid70` (Livox rosette), `vlp16` (Velodyne VLP-16: 16 rings ±15°, one full
    /// turn, about 24k points) or `ouster64` (Ouster OS1-64: 64 rings ±22.5°, 1024 columns).
    /// Ring LiDARs write `ring` and `time` fields, as their drivers do.
    #[arg(long, default_value = "mid70", value_parser = parse_lidar)]
    pub lidar: LidarModel,
    /// What holds the board: `none`, `person` (standing 0.2–0.4 m behind it, hands on its
    /// edges) or `stand` (an easel, a wall 0.3–1 m behind the board).
    #[arg(long, default_value = "none", value_parser = parse_holder)]
    pub holder: Holder,
    /// The room: `plain` (a floor and a wall 6 m ahead) or `furnished` (closed, 7.5 m deep, a
    /// table, a cabinet and a shelf) [default: plain for the mid70 without a holder, else
    /// furnished].
    #[arg(long, value_parser = parse_room)]
    pub room: Option<Room>,
    /// In-plane rotation of the board, degrees: `A` for ±A or `A,B` for a range (up to ±180);
    /// every fourth view is a whole quarter turn [default: about ±17°].
    #[arg(long, value_parser = parse_range, allow_negative_numbers = true)]
    pub roll_deg: Option<[f64; 2]>,
    /// Board distances from the left camera, metres: `A,B` [default: 1.5,3.5]; the far end is
    /// pulled in until a square spans --min-square-px.
    #[arg(long, value_parser = parse_range)]
    pub distance_m: Option<[f64; 2]>,
    /// The smallest square side a view may show, pixels [default: 12].
    #[arg(long)]
    pub min_square_px: Option<f64>,
    /// Largest board tilt about its in-plane axes, degrees [default: 35].
    #[arg(long)]
    pub max_tilt_deg: Option<f64>,
}

/// The rosette's integration window when none is given, seconds.
const ROSETTE_WINDOW_S: f64 = 3.0;

/// A LiDAR model name.
fn parse_lidar(s: &str) -> Result<LidarModel, String> {
    LidarModel::from_name(s).ok_or_else(|| format!("expected mid70, vlp16 or ouster64, got `{s}`"))
}

/// A holder name.
fn parse_holder(s: &str) -> Result<Holder, String> {
    Holder::from_name(s).ok_or_else(|| format!("expected none, person or stand, got `{s}`"))
}

/// A room name.
fn parse_room(s: &str) -> Result<Room, String> {
    match s {
        "plain" => Ok(Room::Plain),
        "furnished" => Ok(Room::Furnished),
        _ => Err(format!("expected plain or furnished, got `{s}`")),
    }
}

/// `A` (the range ±A) or `A,B` (finite, A ≤ B).
fn parse_range(s: &str) -> Result<[f64; 2], String> {
    let nums: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    let range = match nums.as_deref() {
        Ok([a]) => [-a.abs(), a.abs()],
        Ok([a, b]) => [*a, *b],
        _ => return Err(format!("expected A or A,B (numbers), got `{s}`")),
    };
    if range.iter().all(|v| v.is_finite()) && range[0] <= range[1] {
        Ok(range)
    } else {
        Err(format!("expected finite A ≤ B, got `{s}`"))
    }
}

impl CalibArgs {
    /// The session flags over the calibration defaults.
    fn apply(&self, opts: &mut CalibOptions) -> anyhow::Result<()> {
        let window = self.common.window_s;
        opts.lidar.window_s = window.unwrap_or(ROSETTE_WINDOW_S);
        opts.rings = self.lidar.ring_config().map(|mut r| {
            if let Some(w) = window {
                r.sweeps = (w / 0.1).round().max(1.0) as u32;
            }
            r
        });
        opts.holder = self.holder;
        let plain = self.lidar == LidarModel::Mid70 && self.holder == Holder::None;
        opts.room = self
            .room
            .unwrap_or(if plain { Room::Plain } else { Room::Furnished });
        if let Some(r) = self.roll_deg {
            anyhow::ensure!(
                r[0] >= -180.0 && r[1] <= 180.0,
                "--roll-deg must lie within ±180, got {r:?}"
            );
        }
        opts.roll_deg = self.roll_deg;
        if let Some(d) = self.distance_m {
            anyhow::ensure!(d[0] > 0.0, "--distance-m must be > 0, got {d:?}");
            opts.distance_m = d;
        }
        if let Some(m) = self.min_square_px {
            anyhow::ensure!(
                m.is_finite() && m >= 0.0,
                "--min-square-px must be ≥ 0, got {m}"
            );
            opts.min_square_px = m;
        }
        if let Some(t) = self.max_tilt_deg {
            anyhow::ensure!(
                (0.0..90.0).contains(&t),
                "--max-tilt-deg must be in [0, 90), got {t}"
            );
            opts.max_tilt_deg = t;
        }
        Ok(())
    }
}

/// Runs `synth field` or `synth calib`.
pub fn run(cmd: &SynthCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        SynthCommand::Field(a) => run_field(a),
        SynthCommand::Calib(a) => run_calib(a),
    }
}

/// The defaults, built in so that `synth` runs from any directory.
const DEFAULT_RIG: (&str, &str) = (
    "calib/zed2i-mid70.json (built in)",
    include_str!("../../calib/zed2i-mid70.json"),
);
const DEFAULT_BOARD: (&str, &str) = (
    "calib/boards/checker-8x5-80mm.json (built in)",
    include_str!("../../calib/boards/checker-8x5-80mm.json"),
);

/// `--rig`, or the built-in rig.
fn load_rig(c: &CommonArgs) -> anyhow::Result<Rig> {
    Ok(match &c.rig {
        Some(p) => io::read_rig(p)?,
        None => io::rig_from_json(DEFAULT_RIG.1.as_bytes(), Path::new(DEFAULT_RIG.0))?.0,
    })
}

/// The input files given (the built-in defaults are not files).
fn inputs<'a>(given: &[&'a Option<PathBuf>]) -> Vec<&'a Path> {
    given.iter().filter_map(|p| p.as_deref()).collect()
}

fn size(c: &CommonArgs) -> Option<(u32, u32)> {
    c.width_px.zip(c.height_px)
}

fn run_field(a: &FieldArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    let start = Instant::now();
    let rig = rig_for_render(&load_rig(c)?, size(c)).context("preparing the rig")?;
    let mut opts = FieldOptions {
        seed: c.seed,
        effects: c.effects(),
        ..FieldOptions::default()
    };
    opts.lidar.window_s = c.window_s.unwrap_or(ROSETTE_WINDOW_S);
    c.apply_render(&mut opts.render)?;
    prepare_out_dir(&c.out, c.output.force)?;
    let provenance = Provenance::for_run(super::flags::command_line(), &inputs(&[&c.rig]))?;
    write_rig_file(&c.out, &rig, &provenance)?;
    let orchard = build_orchard(&opts.scene, opts.seed, a.captures, opts.effects.wind)?;
    for k in 0..a.captures {
        let cap = render_field_capture(&orchard, &rig, &opts, k)?;
        write_field_capture(&c.out, &rig, &cap, &opts, &provenance, &c.files())?;
    }
    output::line(&format!(
        "wrote {} field captures ({}x{}) to {} in {:.2} s",
        a.captures,
        rig.left.width,
        rig.left.height,
        c.out.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(ExitCode::SUCCESS)
}

fn run_calib(a: &CalibArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    let start = Instant::now();
    let rig = rig_for_render(&load_rig(c)?, size(c)).context("preparing the rig")?;
    let board = match &a.board {
        Some(p) => io::read_board(p)?,
        None => io::board_from_json(DEFAULT_BOARD.1.as_bytes(), Path::new(DEFAULT_BOARD.0))?,
    };
    // A board file without a backing size: the renders need one, so the pattern gets one
    // square of white margin each side (as printed boards have).
    let board = board.with_backing_or_margin(board.square_m);
    let mut opts = CalibOptions {
        seed: c.seed,
        effects: c.effects(),
        ..CalibOptions::default()
    };
    a.apply(&mut opts)?;
    c.apply_render(&mut opts.render)?;
    prepare_out_dir(&c.out, c.output.force)?;
    let provenance =
        Provenance::for_run(super::flags::command_line(), &inputs(&[&c.rig, &a.board]))?;
    write_rig_file(&c.out, &rig, &provenance)?;
    for k in 0..a.views {
        write_calib_view(&c.out, &rig, &board, &opts, &provenance, k, &c.files())?;
    }
    output::line(&format!(
        "wrote {} calibration views to {} in {:.2} s",
        a.views,
        c.out.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_parse_and_apply() {
        assert_eq!(parse_supersample("quincunx"), Ok(Supersample::Quincunx));
        assert_eq!(parse_supersample("3"), Ok(Supersample::Grid(3)));
        assert!(parse_supersample("0").is_err() && parse_supersample("9").is_err());
        assert_eq!(
            parse_pcd_encoding("binary_compressed"),
            Ok(PcdEncoding::BinaryCompressed)
        );
        assert!(parse_pcd_encoding("lzf").is_err());
        let mut c = CommonArgs {
            out: PathBuf::from("x"),
            seed: 0,
            rig: Some(PathBuf::from("r")),
            width_px: None,
            height_px: None,
            no_noise: false,
            no_tailing: false,
            no_wind: false,
            window_s: Some(1.0),
            supersample: Some(Supersample::Grid(2)),
            exposure_diff: -0.25,
            blur_px: Some(0.5),
            pcd_encoding: PcdEncoding::Binary,
            no_dense_truth: true,
            output: crate::cli::flags::WriteFlags::default(),
        };
        let mut r = RenderConfig::default();
        c.apply_render(&mut r).unwrap();
        assert_eq!(r.supersample, Supersample::Grid(2));
        assert!((r.right_exposure_gain - 0.75).abs() < 1e-12 && r.blur_px == 0.5);
        assert!(!c.files().dense_truth);
        c.exposure_diff = -1.0;
        assert!(c.apply_render(&mut r).is_err());
    }
}
