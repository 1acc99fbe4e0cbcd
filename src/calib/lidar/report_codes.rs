//! The codes that the LiDAR calibration's quality report carries: why a pose was left out and
//! where the standard deviations come from. They are written as the kebab-case strings the
//! report has always had, and their schema stays a plain string.

use serde::Serialize;

/// Why a pose was left out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DropReason {
    /// The image gave no board corners, or no board pose from them.
    NoCorners,
    /// No planar patch of the board's size in the cloud.
    BoardNotFound,
    /// The LiDAR board disagrees with the camera's beyond the noise.
    Disagrees,
    /// The capture folder lacks an input.
    BadInput,
}

impl DropReason {
    /// The code as written in the report: `no-corners`, `board-not-found`, `disagrees`,
    /// `bad-input`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::NoCorners => "no-corners",
            Self::BoardNotFound => "board-not-found",
            Self::Disagrees => "disagrees",
            Self::BadInput => "bad-input",
        }
    }
}

impl std::fmt::Display for DropReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where the extrinsic's standard deviations come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StdSource {
    /// The formal covariance `(JᵀWJ)⁻¹`.
    Formal,
    /// Leave-one-pose-out, when it exceeds the formal covariance.
    Jackknife,
}

impl StdSource {
    /// The code as written in the report: `formal` or `jackknife`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Formal => "formal",
            Self::Jackknife => "jackknife",
        }
    }
}

impl std::fmt::Display for StdSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serialised_as_their_codes() {
        for r in [
            DropReason::NoCorners,
            DropReason::BoardNotFound,
            DropReason::Disagrees,
            DropReason::BadInput,
        ] {
            assert_eq!(
                serde_json::to_string(&r).unwrap(),
                format!("\"{}\"", r.as_str())
            );
        }
        for s in [StdSource::Formal, StdSource::Jackknife] {
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.as_str())
            );
        }
    }
}
