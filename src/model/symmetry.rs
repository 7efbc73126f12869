//! The 8 symmetries of the square about the box centre, in docs/model.md's order.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Symmetry {
    Identity,
    /// Counter-clockwise by 90 degrees.
    Rot90,
    Rot180,
    Rot270,
    /// `x -> 1 - x`.
    MirrorX,
    /// `y -> 1 - y`.
    MirrorY,
    /// Swap `x` and `y`.
    MirrorDiagonal,
    /// `(x, y) -> (1 - y, 1 - x)`.
    MirrorAntiDiagonal,
}

impl Symmetry {
    /// docs/model.md's order, which numbers polarizations.
    pub const ALL: [Symmetry; 8] = [
        Symmetry::Identity,
        Symmetry::Rot90,
        Symmetry::Rot180,
        Symmetry::Rot270,
        Symmetry::MirrorX,
        Symmetry::MirrorY,
        Symmetry::MirrorDiagonal,
        Symmetry::MirrorAntiDiagonal,
    ];

    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&s| s == self).unwrap()
    }

    pub fn name(self) -> &'static str {
        match self {
            Symmetry::Identity => "identity",
            Symmetry::Rot90 => "rot90",
            Symmetry::Rot180 => "rot180",
            Symmetry::Rot270 => "rot270",
            Symmetry::MirrorX => "mirror-x",
            Symmetry::MirrorY => "mirror-y",
            Symmetry::MirrorDiagonal => "mirror-diagonal",
            Symmetry::MirrorAntiDiagonal => "mirror-anti-diagonal",
        }
    }

    /// The image of a point of the box.
    #[inline]
    pub fn apply(self, x: f64, y: f64) -> (f64, f64) {
        match self {
            Symmetry::Identity => (x, y),
            Symmetry::Rot90 => (1.0 - y, x),
            Symmetry::Rot180 => (1.0 - x, 1.0 - y),
            Symmetry::Rot270 => (y, 1.0 - x),
            Symmetry::MirrorX => (1.0 - x, y),
            Symmetry::MirrorY => (x, 1.0 - y),
            Symmetry::MirrorDiagonal => (y, x),
            Symmetry::MirrorAntiDiagonal => (1.0 - y, 1.0 - x),
        }
    }

    /// `self` after `first`: `(self ∘ first)(p) = self(first(p))`.
    pub fn after(self, first: Symmetry) -> Symmetry {
        // Identify the composition by its action on two generic points.
        let probe = [(0.1, 0.3), (0.7, 0.2)];
        let images: Vec<(f64, f64)> = probe
            .iter()
            .map(|&(x, y)| {
                let (u, v) = first.apply(x, y);
                self.apply(u, v)
            })
            .collect();
        *Self::ALL
            .iter()
            .find(|g| {
                probe.iter().zip(&images).all(|(&(x, y), &(u, v))| {
                    let (a, b) = g.apply(x, y);
                    (a - u).abs() < 1e-12 && (b - v).abs() < 1e-12
                })
            })
            .expect("the symmetries of the square form a group")
    }

    /// Apply to every disk of a configuration `(x_0, y_0, ...)`.
    pub fn transform(self, positions: &[f64]) -> Vec<f64> {
        positions
            .chunks_exact(2)
            .flat_map(|p| {
                let (x, y) = self.apply(p[0], p[1]);
                [x, y]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_closure_and_inverses() {
        for a in Symmetry::ALL {
            let has_inverse = Symmetry::ALL
                .iter()
                .any(|&b| b.after(a) == Symmetry::Identity);
            assert!(has_inverse, "{a:?}");
        }
        assert_eq!(Symmetry::Rot90.after(Symmetry::Rot90), Symmetry::Rot180);
        assert_eq!(Symmetry::Rot90.after(Symmetry::Rot270), Symmetry::Identity);
        assert_eq!(Symmetry::MirrorX.after(Symmetry::MirrorY), Symmetry::Rot180);
    }

    #[test]
    fn rot90_is_counter_clockwise() {
        // The lower-right corner goes to the upper right.
        assert_eq!(Symmetry::Rot90.apply(1.0, 0.0), (1.0, 1.0));
    }
}
