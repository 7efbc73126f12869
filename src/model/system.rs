//! The system of docs/model.md: `N` disks in the unit box, their size classes and labels.

use serde::{Deserialize, Serialize};

use crate::error::BasinsError;

/// Smallest and largest `N` the model allows (docs/model.md, "The system").
pub const N_MIN: usize = 2;
pub const N_MAX: usize = 100;

/// Diameter ratio of large to small disks in a bidisperse system.
pub const BIDISPERSE_RATIO: f64 = 1.4;

/// Size classes of the disks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sizes {
    /// All `a_i = 1`.
    #[serde(alias = "monodisperse")]
    Mono,
    /// `floor(N/2)` large disks (`a_i = 1.4`) after `N - floor(N/2)` small ones (`a_i = 1`).
    #[serde(alias = "bidisperse")]
    Bi,
}

impl std::fmt::Display for Sizes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Sizes::Mono => "mono",
            Sizes::Bi => "bi",
        })
    }
}

impl std::str::FromStr for Sizes {
    type Err = BasinsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mono" | "monodisperse" => Ok(Sizes::Mono),
            "bi" | "bidisperse" => Ok(Sizes::Bi),
            other => Err(BasinsError::invalid(format!(
                "unknown size classes '{other}': expected 'mono' or 'bi'"
            ))),
        }
    }
}

/// `N` disks with their relative sizes `a_i`; labels are small disks first.
/// Serialised as `{n, sizes}` (what the rest derives from), checked again
/// when read: a browser worker rebuilds the system a chunk names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "SystemSpec", try_from = "SystemSpec")]
pub struct System {
    sizes: Sizes,
    /// Relative diameters `a_i`, label order.
    relative: Vec<f64>,
    /// Number of small disks `N_s` (labels `0..N_s`).
    n_small: usize,
    /// `sum_i a_i^2`, which ties the scale `s` to `phi`.
    sum_a2: f64,
}

/// The serialised form of a [`System`].
#[derive(Clone, Copy, Serialize, Deserialize)]
struct SystemSpec {
    n: usize,
    sizes: Sizes,
}

impl From<System> for SystemSpec {
    fn from(system: System) -> SystemSpec {
        SystemSpec {
            n: system.n(),
            sizes: system.sizes(),
        }
    }
}

impl TryFrom<SystemSpec> for System {
    type Error = BasinsError;
    fn try_from(spec: SystemSpec) -> Result<System, BasinsError> {
        System::new(spec.n, spec.sizes)
    }
}

impl System {
    pub fn new(n: usize, sizes: Sizes) -> Result<Self, BasinsError> {
        if !(N_MIN..=N_MAX).contains(&n) {
            return Err(BasinsError::invalid(format!(
                "N = {n} is out of range: the model allows {N_MIN} <= N <= {N_MAX}"
            )));
        }
        let n_large = match sizes {
            Sizes::Mono => 0,
            Sizes::Bi => n / 2,
        };
        let n_small = n - n_large;
        let relative: Vec<f64> = (0..n)
            .map(|i| if i < n_small { 1.0 } else { BIDISPERSE_RATIO })
            .collect();
        let sum_a2 = relative.iter().map(|a| a * a).sum();
        Ok(System {
            sizes,
            relative,
            n_small,
            sum_a2,
        })
    }

    pub fn n(&self) -> usize {
        self.relative.len()
    }
    pub fn sizes(&self) -> Sizes {
        self.sizes
    }
    pub fn n_small(&self) -> usize {
        self.n_small
    }
    pub fn n_large(&self) -> usize {
        self.n() - self.n_small
    }
    /// Relative diameters `a_i` in label order.
    pub fn relative_diameters(&self) -> &[f64] {
        &self.relative
    }
    pub fn sum_a2(&self) -> f64 {
        self.sum_a2
    }
    /// Size class of a label: 0 small, 1 large.
    pub fn class_of(&self, label: usize) -> usize {
        usize::from(label >= self.n_small)
    }
    /// The labels of one size class.
    pub fn class_labels(&self, class: usize) -> std::ops::Range<usize> {
        if class == 0 {
            0..self.n_small
        } else {
            self.n_small..self.n()
        }
    }

    /// The small diameter `s` at packing fraction `phi`: `phi = pi s^2 sum a_i^2 / 4`.
    ///
    /// Every engine computes diameters through this one expression so that the
    /// CPU reference and the GPU kernels round identically.
    pub fn scale_for_phi(&self, phi: f64) -> f64 {
        (4.0 * phi / (std::f64::consts::PI * self.sum_a2)).sqrt()
    }

    /// The packing fraction of scale `s`.
    pub fn phi_for_scale(&self, s: f64) -> f64 {
        std::f64::consts::PI * s * s * self.sum_a2 / 4.0
    }

    /// Number of permutations of equal-size labels, `N_s! N_l!` (saturating).
    pub fn label_permutations(&self) -> f64 {
        factorial(self.n_small) * factorial(self.n_large())
    }
}

pub fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bidisperse_labels_are_small_first() {
        let sys = System::new(5, Sizes::Bi).unwrap();
        assert_eq!(sys.n_small(), 3);
        assert_eq!(sys.n_large(), 2);
        assert_eq!(sys.relative_diameters(), &[1.0, 1.0, 1.0, 1.4, 1.4]);
        assert_eq!(sys.class_of(2), 0);
        assert_eq!(sys.class_of(3), 1);
    }

    #[test]
    fn scale_and_phi_are_inverse() {
        let sys = System::new(4, Sizes::Bi).unwrap();
        let s = sys.scale_for_phi(0.7);
        assert!((sys.phi_for_scale(s) - 0.7).abs() < 1e-15);
    }

    #[test]
    fn n_out_of_range_is_refused() {
        assert!(System::new(1, Sizes::Mono).is_err());
        assert!(System::new(101, Sizes::Mono).is_err());
        let msg = System::new(101, Sizes::Mono).unwrap_err().to_string();
        assert!(msg.contains("N = 101"), "{msg}");
    }
}
