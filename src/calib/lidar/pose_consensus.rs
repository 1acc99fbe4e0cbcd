//! The first extrinsic without a prior, by consensus across poses: every pose's cloud may hold
//! several board-sized planar patches (a cabinet door, a person's torso, a picture on the
//! wall), and only the true boards agree on one extrinsic with the camera's board poses.
//! RANSAC over poses: three poses' candidates give a hypothesis (the closed-form start from
//! their planes); a pose agrees when one of its candidates, carried into the camera frame, lies
//! on the camera's board (normal and centre). The hypothesis most poses agree with wins; its
//! agreeing candidates give the start. Shuffled clouds or the wrong board leave no consensus.

use nalgebra::Point3;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::board_plane::Plane;
use super::extrinsic_init::closed_form_left_from_lidar;
use crate::geom::{Left, Lidar, Transform};

/// A pose as the consensus sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsensusPose {
    /// The camera's board plane, left frame.
    pub camera_plane: Plane,
    /// The backing board's centre, left frame, metres.
    pub camera_centre_m: Point3<f64>,
    /// Candidate boards in the cloud: plane and centre, LiDAR frame.
    pub candidates: Vec<(Plane, Point3<f64>)>,
}

/// Knobs of the consensus.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsensusConfig {
    /// Hypotheses drawn (2000: with a third of the poses holding a wrong candidate as their
    /// only one, the chance that none of 2000 triples is clean is below 1e-300).
    pub hypotheses: usize,
    /// A candidate agrees when its normal is within this of the camera's, degrees (6: the
    /// LiDAR plane fit of a board with 2–3 cm range noise is good to a degree or two).
    pub max_angle_deg: f64,
    /// … and its centre within this of the camera's plus `centre_tol_per_m` times the range,
    /// metres (0.15 + 0.03/m: a ring LiDAR's rectangle centre is off by up to half a ring
    /// spacing, and a hand on the board's edge moves it by centimetres).
    pub centre_tol_m: f64,
    /// See `centre_tol_m` (0.03).
    pub centre_tol_per_m: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for ConsensusConfig {
    fn default() -> Self {
        Self {
            hypotheses: 2000,
            max_angle_deg: 6.0,
            centre_tol_m: 0.15,
            centre_tol_per_m: 0.03,
            seed: 0,
        }
    }
}

/// The consensus found.
#[derive(Clone, Debug, PartialEq)]
pub struct Consensus {
    /// The start: the closed form on all agreeing poses.
    pub left_from_lidar: Transform<Left, Lidar>,
    /// Per pose, the candidate that agrees (index into its candidates).
    pub chosen: Vec<Option<usize>>,
}

impl Consensus {
    /// Poses that agree.
    #[must_use]
    pub fn agreeing(&self) -> usize {
        self.chosen.iter().filter(|c| c.is_some()).count()
    }
}

/// The candidate of `pose` that agrees with `left_from_lidar` best, and its cost.
fn agreement(
    pose: &ConsensusPose,
    left_from_lidar: &Transform<Left, Lidar>,
    cfg: &ConsensusConfig,
) -> Option<(usize, f64)> {
    let range = pose.camera_centre_m.coords.norm();
    let tol = cfg.centre_tol_m + cfg.centre_tol_per_m * range;
    let max_angle = cfg.max_angle_deg.to_radians();
    pose.candidates
        .iter()
        .enumerate()
        .filter_map(|(k, (plane, centre))| {
            let n = left_from_lidar.transform_vector(&plane.normal);
            let c = left_from_lidar.transform_point(centre);
            let angle = n.angle(&pose.camera_plane.normal);
            let dist = (c - pose.camera_centre_m).norm();
            (angle <= max_angle && dist <= tol).then_some((k, angle / max_angle + dist / tol))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

fn score(
    poses: &[ConsensusPose],
    left_from_lidar: &Transform<Left, Lidar>,
    cfg: &ConsensusConfig,
) -> (usize, f64, Vec<Option<usize>>) {
    let mut n = 0;
    let mut cost = 0.0;
    let chosen = poses
        .iter()
        .map(|p| {
            agreement(p, left_from_lidar, cfg).map(|(k, c)| {
                n += 1;
                cost += c;
                k
            })
        })
        .collect();
    (n, cost, chosen)
}

fn start_from(poses: &[ConsensusPose], chosen: &[Option<usize>]) -> Option<Transform<Left, Lidar>> {
    let planes: Vec<(Plane, Plane)> = poses
        .iter()
        .zip(chosen)
        .filter_map(|(p, c)| Some((p.camera_plane, p.candidates.get((*c)?)?.0)))
        .collect();
    closed_form_left_from_lidar(&planes).ok()
}

/// The consensus of `poses`, or `None` when no three poses with candidates agree.
#[must_use]
pub fn pose_consensus(poses: &[ConsensusPose], cfg: &ConsensusConfig) -> Option<Consensus> {
    let with: Vec<usize> = (0..poses.len())
        .filter(|&i| poses.get(i).is_some_and(|p| !p.candidates.is_empty()))
        .collect();
    if with.len() < 3 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut best: Option<(usize, f64, Vec<Option<usize>>)> = None;
    for _ in 0..cfg.hypotheses {
        let mut pick = [0usize; 3];
        for p in &mut pick {
            *p = with[rng.random_range(0..with.len())];
        }
        if pick[0] == pick[1] || pick[1] == pick[2] || pick[0] == pick[2] {
            continue;
        }
        let mut chosen = vec![None; poses.len()];
        for &i in &pick {
            let n = poses.get(i).map_or(0, |p| p.candidates.len());
            if let Some(c) = chosen.get_mut(i) {
                *c = Some(rng.random_range(0..n.max(1)));
            }
        }
        let Some(h) = start_from(poses, &chosen) else {
            continue;
        };
        let s = score(poses, &h, cfg);
        let better = best
            .as_ref()
            .is_none_or(|b| s.0 > b.0 || (s.0 == b.0 && s.1 < b.1));
        if better {
            best = Some(s);
        }
    }
    let (n, _, mut chosen) = best?;
    if n < 3 {
        return None;
    }
    // Refit on every agreeing pose, then re-pick the candidates once with the refit.
    let mut start = start_from(poses, &chosen)?;
    let again = score(poses, &start, cfg);
    if again.0 >= n {
        chosen = again.2;
        start = start_from(poses, &chosen).unwrap_or(start);
    }
    Some(Consensus {
        left_from_lidar: start,
        chosen,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn finds_the_extrinsic_among_wrong_candidates_and_fails_on_shuffled_clouds() {
        let truth: Transform<Left, Lidar> = Transform::from_rodrigues(
            Vector3::new(1.2, -1.2, 1.2),
            Vector3::new(0.05, -0.08, 0.12),
        );
        let lidar_from_left = truth.inverse();
        let mut poses = Vec::new();
        for i in 0..20 {
            let f = f64::from(i);
            let n = Vector3::new(0.3 * (f * 0.9).sin(), 0.3 * (f * 1.7).cos(), 1.0).normalize();
            let c = Vector3::new(0.5 * (f * 0.4).sin(), 0.3 * (f * 0.8).cos(), 2.0 + 0.15 * f);
            let camera_plane = Plane::through(&c, &n).unwrap();
            let lc = lidar_from_left.transform_point(&Point3::from(c));
            let ln = lidar_from_left.transform_vector(&n);
            let board = (Plane::through(&lc.coords, &ln).unwrap(), lc);
            // A wall-mounted cabinet door: the same in every pose.
            let door_c = Point3::new(4.0, 1.5, 0.2);
            let door = (
                Plane::through(&door_c.coords, &Vector3::x()).unwrap(),
                door_c,
            );
            let candidates = match i % 3 {
                0 => vec![door],
                1 => vec![door, board],
                _ => vec![board, door],
            };
            poses.push(ConsensusPose {
                camera_plane,
                camera_centre_m: Point3::from(c),
                candidates,
            });
        }
        let c = pose_consensus(&poses, &ConsensusConfig::default()).unwrap();
        let d = c.left_from_lidar.inverse() * truth;
        assert!(
            (d.rotation().matrix() - nalgebra::Matrix3::identity()).norm() < 1e-6
                && d.translation_m().norm() < 1e-6,
            "{:?} {} {:?}",
            d,
            c.agreeing(),
            c.chosen
        );
        assert_eq!(c.agreeing(), 13, "{:?}", c.chosen);
        // Clouds shuffled between poses: the candidates no longer agree.
        let n = poses.len();
        let mut shuffled = poses.clone();
        for (i, p) in shuffled.iter_mut().enumerate() {
            p.candidates = vec![*poses[(i * 7 + 3) % n].candidates.last().unwrap()];
        }
        let c = pose_consensus(&shuffled, &ConsensusConfig::default());
        assert!(c.as_ref().is_none_or(|c| c.agreeing() <= 5), "{c:?}");
    }
}
