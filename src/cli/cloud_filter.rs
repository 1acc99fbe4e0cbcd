//! `lidarstereo cloud filter --in CLOUD --out CLOUD [--method sor|tspfa] …`: Statistical Outlier
//! Removal or TSPFA stage 1 on a point cloud file.
//!
//! Settings come from the flags, else from `--config FILE`, else from the defaults (paper
//! 001's). The config file is TOML with the flags' names as keys (`method = "tspfa"`,
//! `centre-k = 50`, `split-m = 0.3`): TOML because it is written by hand and TOML has comments
//! (JSON has none), and its `key = value` lines read like the flags they mirror.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use serde::{Deserialize, Serialize};

use super::output;
use lidarstereo::cloud::{
    Axis, NoReturns, PartitionMode, SorParams, SorReport, SorSemantics, TspfaConfig, TspfaReport,
    statistical_outlier_removal_cloud, tspfa_filter,
};
use lidarstereo::io::{self, CloudWriteOptions};

/// The filter to run.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Deserialize, Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum MethodArg {
    /// Statistical Outlier Removal on the whole cloud.
    Sor,
    /// TSPFA stage 1: SOR on a dense centre and a sparse edge, each with its own settings.
    Tspfa,
}

/// Whose SOR rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SemanticsArg {
    /// PCL's StatisticalOutlierRemoval: k neighbours besides the point, keep d <= threshold.
    Pcl,
    /// Open3D's remove_statistical_outlier: k includes the point, keep 0 < d < threshold.
    Open3d,
}

/// What SOR does with no-return points at exactly (0, 0, 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NoReturnsArg {
    /// Drop and count them before filtering.
    Drop,
    /// Filter them as ordinary points, as Open3D and PCL do.
    Keep,
}

/// How TSPFA splits the cloud.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PartitionArg {
    /// Distance from the boresight axis below --split-m.
    Boresight,
    /// Distance from the origin below --split-m.
    Range,
    /// Local spacing below a threshold chosen by Otsu's method.
    Density,
}

/// A LiDAR axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AxisArg {
    /// x (Livox forward).
    X,
    /// y.
    Y,
    /// z.
    Z,
}

/// The settings, as flags and as config-file keys (the same names).
#[derive(Debug, Default, Clone, Args, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FilterSettings {
    /// The filter [default: tspfa].
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// sor: neighbours per point [default: 50].
    #[arg(long)]
    pub k: Option<usize>,
    /// sor: the standard deviation multiplier [default: 0.5].
    #[arg(long)]
    pub std_mul: Option<f64>,
    /// sor: passes, each on the points the previous one kept [default: 1].
    #[arg(long)]
    pub passes: Option<u32>,
    /// Whose SOR rules, for sor and both TSPFA parts [default: pcl].
    #[arg(long, value_enum)]
    pub semantics: Option<SemanticsArg>,
    /// sor: points at exactly (0, 0, 0) (LiDAR no-returns) are dropped first, or kept as
    /// ordinary points as Open3D and PCL keep them: give keep to reproduce a peer's output on
    /// a raw scan that has them [default: drop].
    #[arg(long, value_enum)]
    pub no_returns: Option<NoReturnsArg>,
    /// tspfa: how the centre is chosen [default: boresight].
    #[arg(long, value_enum)]
    pub partition: Option<PartitionArg>,
    /// tspfa: split distance, metres [default: 0.3].
    #[arg(long)]
    pub split_m: Option<f64>,
    /// tspfa: the LiDAR's boresight axis [default: x].
    #[arg(long, value_enum)]
    pub boresight_axis: Option<AxisArg>,
    /// tspfa: neighbours for the density partition's spacing [default: 6].
    #[arg(long)]
    pub density_k: Option<usize>,
    /// tspfa: the centre's k [default: 50].
    #[arg(long)]
    pub centre_k: Option<usize>,
    /// tspfa: the centre's multiplier [default: 0.5].
    #[arg(long)]
    pub centre_std_mul: Option<f64>,
    /// tspfa: the centre's passes [default: 3].
    #[arg(long)]
    pub centre_passes: Option<u32>,
    /// tspfa: the edge's k [default: 6].
    #[arg(long)]
    pub edge_k: Option<usize>,
    /// tspfa: the edge's multiplier [default: 0.5].
    #[arg(long)]
    pub edge_std_mul: Option<f64>,
    /// tspfa: the edge's passes [default: 2].
    #[arg(long)]
    pub edge_passes: Option<u32>,
}

/// Arguments of `cloud filter`.
#[derive(Debug, Args)]
pub struct FilterArgs {
    /// Input cloud (.pcd .ply .bin).
    #[arg(long = "in", value_name = "CLOUD")]
    pub input: PathBuf,
    /// Output cloud (.pcd .ply .bin): the kept points in input order, coordinates unchanged.
    #[arg(long, value_name = "CLOUD")]
    pub out: PathBuf,
    /// The settings.
    #[command(flatten)]
    pub settings: FilterSettings,
    /// A TOML file with the flags' names as keys; flags win over it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The report of `cloud filter --json` (schema `lidarstereo/cloud-filter/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct CloudFilterReport {
    /// Always `lidarstereo/cloud-filter/v1`.
    pub schema: &'static str,
    /// The input file.
    pub input: String,
    /// The output file.
    pub output: String,
    /// The filter run.
    pub method: MethodArg,
    /// sor: the settings used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sor_settings: Option<SorParams>,
    /// sor: what it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sor: Option<SorReport>,
    /// tspfa: the settings used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tspfa_settings: Option<TspfaConfig>,
    /// tspfa: what it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tspfa: Option<TspfaReport>,
    /// Points in the input.
    pub points_in: usize,
    /// Points written.
    pub kept: usize,
}

impl FilterSettings {
    /// These settings, with `other`'s where these have none.
    fn or(self, other: Self) -> Self {
        Self {
            method: self.method.or(other.method),
            k: self.k.or(other.k),
            std_mul: self.std_mul.or(other.std_mul),
            passes: self.passes.or(other.passes),
            semantics: self.semantics.or(other.semantics),
            no_returns: self.no_returns.or(other.no_returns),
            partition: self.partition.or(other.partition),
            split_m: self.split_m.or(other.split_m),
            boresight_axis: self.boresight_axis.or(other.boresight_axis),
            density_k: self.density_k.or(other.density_k),
            centre_k: self.centre_k.or(other.centre_k),
            centre_std_mul: self.centre_std_mul.or(other.centre_std_mul),
            centre_passes: self.centre_passes.or(other.centre_passes),
            edge_k: self.edge_k.or(other.edge_k),
            edge_std_mul: self.edge_std_mul.or(other.edge_std_mul),
            edge_passes: self.edge_passes.or(other.edge_passes),
        }
    }

    fn semantics(&self) -> SorSemantics {
        match self.semantics {
            Some(SemanticsArg::Open3d) => SorSemantics::Open3d,
            _ => SorSemantics::Pcl,
        }
    }

    fn sor(&self) -> anyhow::Result<SorParams> {
        let tspfa_only = [
            ("partition", self.partition.is_some()),
            ("split-m", self.split_m.is_some()),
            ("boresight-axis", self.boresight_axis.is_some()),
            ("density-k", self.density_k.is_some()),
            ("centre-k", self.centre_k.is_some()),
            ("centre-std-mul", self.centre_std_mul.is_some()),
            ("centre-passes", self.centre_passes.is_some()),
            ("edge-k", self.edge_k.is_some()),
            ("edge-std-mul", self.edge_std_mul.is_some()),
            ("edge-passes", self.edge_passes.is_some()),
        ];
        if let Some((name, _)) = tspfa_only.iter().find(|(_, set)| *set) {
            bail!("{name} applies to --method tspfa only");
        }
        Ok(SorParams {
            k: self.k.unwrap_or(50),
            std_mul: self.std_mul.unwrap_or(0.5),
            passes: self.passes.unwrap_or(1),
            semantics: self.semantics(),
        })
    }

    fn no_returns(&self) -> NoReturns {
        match self.no_returns {
            Some(NoReturnsArg::Keep) => NoReturns::Keep,
            _ => NoReturns::Drop,
        }
    }

    fn tspfa(&self) -> anyhow::Result<TspfaConfig> {
        if self.k.is_some() || self.std_mul.is_some() || self.passes.is_some() {
            bail!(
                "k, std-mul and passes apply to --method sor; for tspfa give centre-k, \
                 centre-std-mul, centre-passes, edge-k, edge-std-mul, edge-passes"
            );
        }
        if self.no_returns.is_some() {
            // Kept, they would all sit on the boresight, in the dense centre.
            bail!("no-returns applies to --method sor only (tspfa always drops them)");
        }
        let d = TspfaConfig::default();
        let semantics = self.semantics();
        Ok(TspfaConfig {
            partition: match self.partition {
                Some(PartitionArg::Range) => PartitionMode::Range,
                Some(PartitionArg::Density) => PartitionMode::Density,
                _ => PartitionMode::Boresight,
            },
            split_m: self.split_m.unwrap_or(d.split_m),
            boresight_axis: match self.boresight_axis {
                Some(AxisArg::Y) => Axis::Y,
                Some(AxisArg::Z) => Axis::Z,
                _ => Axis::X,
            },
            density_k: self.density_k.unwrap_or(d.density_k),
            centre: SorParams {
                k: self.centre_k.unwrap_or(d.centre.k),
                std_mul: self.centre_std_mul.unwrap_or(d.centre.std_mul),
                passes: self.centre_passes.unwrap_or(d.centre.passes),
                semantics,
            },
            edge: SorParams {
                k: self.edge_k.unwrap_or(d.edge.k),
                std_mul: self.edge_std_mul.unwrap_or(d.edge.std_mul),
                passes: self.edge_passes.unwrap_or(d.edge.passes),
                semantics,
            },
        })
    }
}

/// Reads a settings file (TOML, the flags' names as keys).
fn read_settings(path: &Path) -> anyhow::Result<FilterSettings> {
    super::args::read_toml(path)
}

fn print_passes(name: &str, passes: &[lidarstereo::cloud::SorPass]) {
    let f = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |x| format!("{:.4}", x * 1e3));
    for (i, p) in passes.iter().enumerate() {
        output::line(&format!(
            "{name:<7} pass {}  in {:>9}  removed {:>8}  mean {} mm  std {} mm  threshold {} mm",
            i + 1,
            p.points_in,
            p.removed,
            f(p.mean_distance_m),
            f(p.std_distance_m),
            f(p.threshold_m)
        ));
    }
}

fn print_report(r: &CloudFilterReport) {
    output::line(&format!("{} -> {}", r.input, r.output));
    if let Some(s) = &r.sor {
        let no_return = match s.no_returns {
            NoReturns::Keep => "kept".to_owned(),
            NoReturns::Drop => s.dropped_no_return.to_string(),
        };
        output::line(&format!(
            "points {}  no-return {no_return}  non-finite {}",
            s.points_in, s.dropped_non_finite
        ));
        print_passes("sor", &s.passes);
    }
    if let Some(t) = &r.tspfa {
        output::line(&format!(
            "points {}  no-return {}  non-finite {}  centre {}  edge {}",
            t.points_in, t.dropped_no_return, t.dropped_non_finite, t.centre.points, t.edge.points
        ));
        if let Some(d) = t.density_threshold_m {
            output::line(&format!("density split at spacing {:.4} mm", d * 1e3));
        }
        print_passes("centre", &t.centre.passes);
        print_passes("edge", &t.edge.passes);
    }
    output::line(&format!("kept {} of {} points", r.kept, r.points_in));
}

/// Runs `cloud filter`.
pub fn run(args: &FilterArgs) -> anyhow::Result<ExitCode> {
    let file = match &args.config {
        Some(p) => read_settings(p)?,
        None => FilterSettings::default(),
    };
    let settings = args.settings.clone().or(file);
    super::flags::refuse_existing([args.out.as_path()], args.output.force)?;
    let (cloud, _) = io::read_cloud(&args.input).context("cloud filter")?;
    let method = settings.method.unwrap_or(MethodArg::Tspfa);
    let mut report = CloudFilterReport {
        schema: "lidarstereo/cloud-filter/v1",
        input: args.input.display().to_string(),
        output: args.out.display().to_string(),
        method,
        sor_settings: None,
        sor: None,
        tspfa_settings: None,
        tspfa: None,
        points_in: cloud.len(),
        kept: 0,
    };
    let keep = match method {
        MethodArg::Sor => {
            let params = settings.sor()?;
            let out = statistical_outlier_removal_cloud(&cloud, &params, settings.no_returns())?;
            report.sor_settings = Some(params);
            report.kept = out.report.kept;
            report.sor = Some(out.report);
            out.keep
        }
        MethodArg::Tspfa => {
            let config = settings.tspfa()?;
            let out = tspfa_filter(cloud.xyz_m(), &config)?;
            report.tspfa_settings = Some(config);
            report.kept = out.report.kept;
            report.tspfa = Some(out.report);
            out.keep
        }
    };
    let kept = cloud.select(&keep)?;
    let is_ply = io::CloudFormat::from_path(&args.out) == Some(io::CloudFormat::Ply);
    if kept.xyz_f64().is_some() && !is_ply {
        output::warn(&format!(
            "{} holds coordinates that f32 cannot hold; {} stores their f32 rounding (PCD keeps \
             F4 coordinates, as Open3D 0.20 reads F8 ones as zeros; KITTI .bin is f32); write \
             .ply to keep them",
            args.input.display(),
            args.out.display()
        ));
    }
    io::write_cloud(&args.out, &kept, &CloudWriteOptions::default()).context("cloud filter")?;
    if args.output.json {
        output::json(&report)?;
    } else {
        print_report(&report);
    }
    Ok(ExitCode::SUCCESS)
}
