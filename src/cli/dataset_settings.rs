//! The settings of `dataset build`: every projection, TSPFA stage 1, sky-mask (stage 2) and
//! photometric-check (stage 3) parameter, as a flag and as a key of a TOML `--config` file
//! with the flags' names (`centre-k = 50`, `smooth-radius-px = 2`); flags win over the file,
//! the file over the defaults, as in `cloud filter --config`. The resolved settings are
//! recorded in the manifest (`settings.config`).

use std::path::Path;

use anyhow::{Context, bail};
use clap::Args;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use lidarstereo::cloud::{Axis, PartitionMode, SorSemantics};
use lidarstereo::dataset::{
    BuildConfig, Crop, FrameSize, Layout, SplitLayout, SplitRatio, Variant,
};
use lidarstereo::project::{DensifyConfig, PhotometricConfig, SurfaceFit};

/// A clap parser for an enum through its serde names (`boresight`, `open3d`, `plane`).
fn serde_enum<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(Value::String(s.to_owned())).map_err(|e| e.to_string())
}

/// `--variant`: one of Table 4's or `all`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum VariantArg {
    /// No filtering.
    Nf,
    /// Stage 1 only (partitioned SOR).
    Ff,
    /// Stage 2 only (sky mask).
    Sf,
    /// Both stages (Dataset-KS).
    Ks,
    /// All four, one tree each (OUT/<variant>/…).
    All,
}

/// `--preset`: the defaults that the flags and the config file start from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PresetArg {
    /// Paper 001's settings exactly: SOR centre k=50 ×3 passes, edge k=6 ×2 passes, α 0.5;
    /// no foreground-edge test; fixed 5 × 5 averaging.
    Paper,
    /// Beyond the paper, measured on `synth field` truth (640×360, seed 1, 3 s scan: EPE
    /// 0.157 px, bad-3 0.81 %, 88 % of the LiDAR-hit canopy kept; paper: 0.227 px, 1.32 %,
    /// 73 %): one SOR pass per part, a foreground-edge test of 6 mrad, plane fits over four
    /// local point spacings (at most 12 px), stage 3's photometric check.
    Recommended,
}

/// `--layout`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LayoutArg {
    /// KITTI 2015 (training/image_2 …, 16-bit disparity PNG).
    Kitti,
    /// SceneFlow-like (PFM disparity, +inf invalid).
    Sceneflow,
}

/// `--split-layout`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SplitLayoutArg {
    /// One tree, the split in the list files.
    Lists,
    /// One tree per split (OUT/train, OUT/val, OUT/test).
    Folders,
}

impl From<SplitLayoutArg> for SplitLayout {
    fn from(a: SplitLayoutArg) -> Self {
        match a {
            SplitLayoutArg::Lists => Self::Lists,
            SplitLayoutArg::Folders => Self::Folders,
        }
    }
}

/// The build's settings: flags, and keys of `--config` (same names). Unset: the default.
#[derive(Debug, Default, Clone, Args, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct BuildSettings {
    /// The defaults the other settings start from: `recommended` goes beyond paper 001 (one SOR
    /// pass per part, a foreground-edge test, plane fits over four point spacings, occlusion
    /// and edge tests that count the returns SOR dropped, stage 3's photometric check,
    /// densification: on synth captures at 1280×720 with 3 s scans EPE 0.22–0.29 px and bad-3
    /// 0.2–0.3 % over 3.1–3.3× the pixels of the plain projection on seeds 1–5); `paper`
    /// reproduces 001 exactly [default: recommended].
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<PresetArg>,
    /// Which TSPFA variant (paper 001's Table 4) [default: ks].
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<VariantArg>,
    /// Output layout [default: kitti].
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<LayoutArg>,
    /// Where the splits go: `lists` (one training/ tree, the split in train.txt val.txt
    /// test.txt) or `folders` (OUT/train/training/…, OUT/val/…, OUT/test/…, so a loader that
    /// globs a root, such as RAFT-Stereo's KITTI, sees one split; frame numbers and names kept,
    /// the lists stay) [default: lists].
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split_layout: Option<SplitLayoutArg>,
    /// Crop of the rectified images and disparity, WIDTHxHEIGHT (centred) or
    /// WIDTHxHEIGHT+X+Y (top-left corner); applied before --resize; the new K is recorded in
    /// the manifest (settings.output_camera) [default: none].
    #[arg(long, value_name = "WxH[+X+Y]")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<String>,
    /// Resize of the (cropped) images and disparity to WIDTHxHEIGHT: images with a linear
    /// filter, disparity sampled at the nearest pixel and scaled by the width ratio (invalid
    /// stays invalid) [default: none].
    #[arg(long, value_name = "WxH")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resize: Option<String>,
    /// Train:val:test weights [default: 7:2:1].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<String>,
    /// Seed of the split [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,

    /// Stage 1: whose SOR rules, pcl or open3d [default: pcl].
    #[arg(long, value_parser = serde_enum::<SorSemantics>)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub semantics: Option<SorSemantics>,
    /// Stage 1: how the centre is chosen, boresight, range or density [default: boresight].
    #[arg(long, value_parser = serde_enum::<PartitionMode>)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partition: Option<PartitionMode>,
    /// Stage 1: split distance, metres [default: 0.3].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split_m: Option<f64>,
    /// Stage 1: the LiDAR's boresight axis, x, y or z [default: x].
    #[arg(long, value_parser = serde_enum::<Axis>)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boresight_axis: Option<Axis>,
    /// Stage 1: neighbours for the density partition's spacing [default: 6].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_k: Option<usize>,
    /// Stage 1: the centre's k [default: 50].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre_k: Option<usize>,
    /// Stage 1: the centre's std multiplier [default: 0.5].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre_std_mul: Option<f64>,
    /// Stage 1: the centre's passes [default: 3].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre_passes: Option<u32>,
    /// Stage 1: the edge's k [default: 6].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_k: Option<usize>,
    /// Stage 1: the edge's std multiplier [default: 0.5].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_std_mul: Option<f64>,
    /// Stage 1: the edge's passes [default: 2].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_passes: Option<u32>,

    /// Projection: nearest depth kept, metres [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_depth_m: Option<f64>,
    /// Projection: disparities at or above this are dropped, pixels [default: 256].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_disparity_px: Option<f64>,
    /// Projection: occlusion test margin, a fraction of the depth [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occlusion_margin: Option<f64>,
    /// Projection: occlusion window half-size in local point spacings [default: 1.5].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occlusion_window_spacings: Option<f64>,
    /// Projection: smallest occlusion window half-size, pixels [default: 1].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occlusion_min_radius_px: Option<u32>,
    /// Projection: largest occlusion window half-size, pixels [default: 6].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occlusion_max_radius_px: Option<u32>,
    /// Projection: half-size of the box the point spacing is measured in, pixels [default: 4].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing_radius_px: Option<u32>,
    /// Projection: surface averaging half-size, pixels (0: the pixel's own points)
    /// [default: 2].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_radius_px: Option<u32>,
    /// Projection: relative depth band of the averaged points [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_margin: Option<f64>,
    /// Projection: points a kept pixel needs in its averaging window [default: 2].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_support_points: Option<u32>,
    /// Projection: averaging half-size in local point spacings (0: fixed) [default: 4 with
    /// --preset recommended, else 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_radius_spacings: Option<f64>,
    /// Projection: largest averaging half-size, pixels [default: 12 with --preset recommended,
    /// else 6].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_max_radius_px: Option<u32>,
    /// Projection: the estimator, mean or plane [default: plane with --preset recommended, else
    /// mean].
    #[arg(long, value_parser = serde_enum::<SurfaceFit>)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_fit: Option<SurfaceFit>,
    /// Projection: refit without points beyond this many robust σ (0: off) [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust_sigmas: Option<f64>,
    /// Projection: drop a pixel whose own point is this many robust σ off the fit (0: off)
    /// [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub consistency_sigmas: Option<f64>,
    /// Projection: smallest residual the consistency check acts on, pixels [default: 0.5].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub consistency_min_px: Option<f64>,
    /// Projection: foreground-edge test half-size, pixels (0: off) [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_radius_px: Option<u32>,
    /// Projection: foreground-edge test half-size as an angle, milliradians (round(fx·angle)
    /// px; 0: use --edge-radius-px) [default: 6 with --preset recommended, else 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_radius_mrad: Option<f64>,
    /// Projection: relative depth step of the foreground-edge test [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_margin: Option<f64>,
    /// Projection: the occlusion test also counts the returns stage 1 dropped, so background
    /// seen beside a thin structure whose sparse returns SOR removed is still dropped
    /// [default: true with --preset recommended, else false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occlusion_all_returns: Option<bool>,

    /// Stage 2: local Otsu disk radius, pixels [default: 15].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky_radius_px: Option<u32>,
    /// Stage 2: windows whose Otsu class means differ by less are unimodal, gray levels
    /// [default: 32].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky_min_class_gap: Option<u8>,
    /// Stage 2: opening radius of the sky, pixels (0: off) [default: 1].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky_open_radius_px: Option<u8>,
    /// Stage 2: closing radius of the sky, pixels (0: off) [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky_close_radius_px: Option<u8>,
    /// Stage 2: smaller sky components become canopy, pixels [default: 64].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_sky_component_px: Option<u32>,
    /// Stage 2: smaller canopy components become sky, pixels (0: off) [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_canopy_component_px: Option<u32>,

    /// Stage 3: drop ground truth the right image contradicts (census cost), every variant
    /// [default: true with --preset recommended, else false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photometric_check: Option<bool>,
    /// Stage 3: census window half-size, 1 to 3 pixels [default: 3].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub census_radius_px: Option<u32>,
    /// Stage 3: other disparities tried up to this far, pixels [default: 8].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photometric_search_px: Option<u32>,
    /// Stage 3: disparities within this count as the pixel's own, pixels [default: 1].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photometric_tolerance_px: Option<f64>,
    /// Stage 3: cost box half-size, pixels [default: 2].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photometric_aggregate_radius_px: Option<u32>,
    /// Stage 3: drop when another disparity is better by more than this many bits per pixel
    /// of the box [default: 4].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photometric_margin_bits: Option<f64>,

    /// Densify: fill between the kept pixels inside Delaunay triangles that are one surface
    /// (short edges, agreeing depths, no grazing normal, no dropped LiDAR hit inside, the
    /// photometric check where it runs); filled pixels are marked in `disp_fill_0/`
    /// [default: true with --preset recommended, else false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify: Option<bool>,
    /// Densify: longest triangle edge, milliradians [default: 12].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify_max_edge_mrad: Option<f64>,
    /// Densify: longest triangle edge in space, metres [default: 0.04].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify_max_edge_m: Option<f64>,
    /// Densify: vertex depths agree within this fraction [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify_depth_margin: Option<f64>,
    /// Densify: largest angle of the triangle's normal to the line of sight, degrees
    /// [default: 75].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify_max_incidence_deg: Option<f64>,
}

impl BuildSettings {
    /// The flags over the `--config` file (TOML, the flags' names as keys).
    ///
    /// # Errors
    /// When the file cannot be read or holds an unknown key or a bad value.
    pub fn over_file(&self, config: Option<&Path>) -> anyhow::Result<Self> {
        let Some(path) = config else {
            return Ok(self.clone());
        };
        let mut merged: Value = super::args::read_toml(path)?;
        // Checked against the keys before the flags go over it.
        let _: Self = serde_json::from_value(merged.clone())
            .with_context(|| format!("config {}", path.display()))?;
        if let (Some(m), Value::Object(flags)) =
            (merged.as_object_mut(), serde_json::to_value(self)?)
        {
            m.extend(flags);
        }
        Ok(serde_json::from_value(merged)?)
    }

    /// The build configuration these settings give (the defaults where unset).
    ///
    /// # Errors
    /// For a bad `split`.
    pub fn config(&self) -> anyhow::Result<BuildConfig> {
        let mut c = BuildConfig {
            variants: match self.variant.unwrap_or(VariantArg::Ks) {
                VariantArg::All => Variant::ALL.to_vec(),
                VariantArg::Nf => vec![Variant::Nf],
                VariantArg::Ff => vec![Variant::Ff],
                VariantArg::Sf => vec![Variant::Sf],
                VariantArg::Ks => vec![Variant::Ks],
            },
            layout: match self.layout.unwrap_or(LayoutArg::Kitti) {
                LayoutArg::Kitti => Layout::Kitti,
                LayoutArg::Sceneflow => Layout::Sceneflow,
            },
            ..BuildConfig::default()
        };
        if let Some(s) = &self.split {
            c.split = s.parse::<SplitRatio>().map_err(anyhow::Error::msg)?;
        }
        if let Some(l) = self.split_layout {
            c.split_layout = l.into();
        }
        if let Some(s) = &self.crop {
            c.crop = Some(
                s.parse::<Crop>()
                    .map_err(|e| anyhow::anyhow!("crop: {e}"))?,
            );
        }
        if let Some(s) = &self.resize {
            c.resize = Some(
                s.parse::<FrameSize>()
                    .map_err(|e| anyhow::anyhow!("resize: {e}"))?,
            );
        }
        let (t, p, s) = (&mut c.tspfa, &mut c.projection, &mut c.sky);
        let recommended = self.preset.unwrap_or(PresetArg::Recommended) == PresetArg::Recommended;
        if recommended {
            // configs/dataset-ks-paper.toml's comments say why each differs from the paper.
            t.centre.passes = 1;
            t.edge.passes = 1;
            p.edge_radius_mrad = 6.0;
            p.smooth_radius_spacings = 4.0;
            p.smooth_max_radius_px = 12;
            p.surface_fit = SurfaceFit::Plane;
            p.occlusion_all_returns = true;
        }
        set! {
            c.seed => self.seed,
            t.centre.semantics => self.semantics,
            t.edge.semantics => self.semantics,
            t.partition => self.partition,
            t.split_m => self.split_m,
            t.boresight_axis => self.boresight_axis,
            t.density_k => self.density_k,
            t.centre.k => self.centre_k,
            t.centre.std_mul => self.centre_std_mul,
            t.centre.passes => self.centre_passes,
            t.edge.k => self.edge_k,
            t.edge.std_mul => self.edge_std_mul,
            t.edge.passes => self.edge_passes,
            p.min_depth_m => self.min_depth_m,
            p.max_disparity_px => self.max_disparity_px,
            p.occlusion_margin => self.occlusion_margin,
            p.occlusion_window_spacings => self.occlusion_window_spacings,
            p.occlusion_min_radius_px => self.occlusion_min_radius_px,
            p.occlusion_max_radius_px => self.occlusion_max_radius_px,
            p.spacing_radius_px => self.spacing_radius_px,
            p.smooth_radius_px => self.smooth_radius_px,
            p.smooth_margin => self.smooth_margin,
            p.min_support_points => self.min_support_points,
            p.smooth_radius_spacings => self.smooth_radius_spacings,
            p.smooth_max_radius_px => self.smooth_max_radius_px,
            p.surface_fit => self.surface_fit,
            p.robust_sigmas => self.robust_sigmas,
            p.consistency_sigmas => self.consistency_sigmas,
            p.consistency_min_px => self.consistency_min_px,
            p.edge_margin => self.edge_margin,
            p.occlusion_all_returns => self.occlusion_all_returns,
            s.radius_px => self.sky_radius_px,
            s.min_class_gap => self.sky_min_class_gap,
            s.open_radius_px => self.sky_open_radius_px,
            s.close_radius_px => self.sky_close_radius_px,
            s.min_sky_component_px => self.min_sky_component_px,
            s.min_canopy_component_px => self.min_canopy_component_px,
        }
        p.set_edge_radius(self.edge_radius_px, self.edge_radius_mrad);
        let stage3 = [
            self.census_radius_px.is_some(),
            self.photometric_search_px.is_some(),
            self.photometric_tolerance_px.is_some(),
            self.photometric_aggregate_radius_px.is_some(),
            self.photometric_margin_bits.is_some(),
        ];
        if self.photometric_check.unwrap_or(recommended) {
            let mut ph = PhotometricConfig::default();
            set! {
                ph.census_radius_px => self.census_radius_px,
                ph.search_px => self.photometric_search_px,
                ph.tolerance_px => self.photometric_tolerance_px,
                ph.aggregate_radius_px => self.photometric_aggregate_radius_px,
                ph.margin_bits => self.photometric_margin_bits,
            }
            c.photometric = Some(ph);
        } else if stage3.contains(&true) {
            bail!("census-radius-px and photometric-* apply with --photometric-check only");
        }
        let densify_keys = [
            self.densify_max_edge_mrad.is_some(),
            self.densify_max_edge_m.is_some(),
            self.densify_depth_margin.is_some(),
            self.densify_max_incidence_deg.is_some(),
        ];
        if self.densify.unwrap_or(recommended) {
            let mut dc = DensifyConfig::default();
            set! {
                dc.max_edge_mrad => self.densify_max_edge_mrad,
                dc.max_edge_m => self.densify_max_edge_m,
                dc.depth_margin => self.densify_depth_margin,
                dc.max_incidence_deg => self.densify_max_incidence_deg,
            }
            dc.validate()?;
            c.densify = Some(dc);
        } else if densify_keys.contains(&true) {
            bail!("densify-* settings apply with --densify only");
        }
        c.projection.validate()?;
        Ok(c)
    }
}
