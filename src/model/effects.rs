//! The protocol's effects: the parts of the packing finder that act on a
//! trajectory only when its state calls for them (a saddle, a creeping
//! state, a floppy one, a long relaxation), and the tally of what each did.
//!
//! Every [`RunResult`](super::RunResult) carries its [`Effects`]: how often
//! each effect ran on that trajectory and the MD steps it cost, so that a
//! census or a map can say on how many starts each one ran and what it
//! cost (docs/accuracy.md, "What each effect costs and how often it runs").
//! The MD-step tallies are exclusive: the first run's own steps, the
//! retries' compressions, the descents and the confirmations add up to the
//! trajectory's `md_steps`; FIRE's steps are a part of those.

use serde::{Deserialize, Serialize};

/// One part of the protocol: what a field of the table
/// ([`super::protocol::fields::FIELDS`]) belongs to, and, for the parts
/// that run only where a state calls for them, a line of the effect report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Effect {
    /// The damped molecular dynamics of every relaxation.
    Dynamics,
    /// The compression and its bisection on `V/N`.
    Compression,
    /// When a relaxation ends, or fails.
    Stopping,
    /// Random kicks at the start of every relaxation with contacts.
    Kick,
    /// One more relaxation at a tighter `K_tol` before a state counts as jammed.
    Confirmation,
    /// The eigenproblem of the all-disk dynamical matrix of a jammed state.
    MatrixCheck,
    /// A saddle relaxed down its unstable modes at fixed `phi`.
    Descent,
    /// A floppy state at rest displaced along its soft modes.
    SoftModes,
    /// The compression restarted from a state that left the window.
    Retry,
    /// A long relaxation of the resolution finished by FIRE.
    Fire,
}

impl Effect {
    /// Every part, in the order of docs/model.md.
    pub const ALL: [Effect; 10] = [
        Effect::Dynamics,
        Effect::Compression,
        Effect::Stopping,
        Effect::Kick,
        Effect::Confirmation,
        Effect::MatrixCheck,
        Effect::Descent,
        Effect::SoftModes,
        Effect::Retry,
        Effect::Fire,
    ];

    /// The parts that run only on the states that call for them: the
    /// lines of an effect report, in its order.
    pub const TALLIED: [Effect; 6] = [
        Effect::MatrixCheck,
        Effect::Descent,
        Effect::Confirmation,
        Effect::SoftModes,
        Effect::Retry,
        Effect::Fire,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Effect::Dynamics => "dynamics",
            Effect::Compression => "compression",
            Effect::Stopping => "stopping",
            Effect::Kick => "kick",
            Effect::Confirmation => "confirmation",
            Effect::MatrixCheck => "matrix-check",
            Effect::Descent => "descent",
            Effect::SoftModes => "soft-modes",
            Effect::Retry => "retry",
            Effect::Fire => "fire",
        }
    }

    /// What it does, and on which states it runs.
    pub fn help(self) -> &'static str {
        match self {
            Effect::Dynamics => "damped velocity Verlet in every relaxation",
            Effect::Compression => "the compression steps and the bisection on V/N",
            Effect::Stopping => "the K/N that ends a relaxation, and its step limit",
            Effect::Kick => "a seeded kick at the start of every relaxation with contacts",
            Effect::Confirmation => {
                "one more relaxation at confirm_k_tol, on a jammed state that still creeps"
            }
            Effect::MatrixCheck => {
                "the all-disk dynamical matrix of a jammed state: saddle, floppy or MS"
            }
            Effect::Descent => "a saddle relaxed down its unstable modes at fixed phi",
            Effect::SoftModes => {
                "a floppy state at rest displaced along its soft modes, then compressed again"
            }
            Effect::Retry => "the compression restarted from a state that left the window",
            Effect::Fire => {
                "a relaxation of the resolution still running after 1e5 steps, finished by FIRE"
            }
        }
    }

    /// What one run of it costs, in the report's words.
    pub fn unit(self) -> &'static str {
        match self {
            Effect::MatrixCheck => "eigenproblems",
            Effect::SoftModes => "steps taken",
            _ => "runs",
        }
    }

    pub fn from_name(name: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == name)
    }
}

impl std::fmt::Display for Effect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How often one effect ran on a trajectory, and the MD steps it took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tally {
    pub runs: u32,
    pub md_steps: u64,
}

impl Tally {
    pub fn is_zero(&self) -> bool {
        self.runs == 0 && self.md_steps == 0
    }

    fn add(&mut self, other: Tally) {
        self.runs = self.runs.saturating_add(other.runs);
        self.md_steps = self.md_steps.saturating_add(other.md_steps);
    }
}

/// What every tallied effect did on one trajectory. Every tally is written,
/// zero or not: the web page's workers exchange results as postcard, which
/// is not self-describing, so a skipped field would shift every byte after
/// it. Records written before the tallies existed read as all zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Effects {
    pub matrix_check: Tally,
    pub descent: Tally,
    pub confirmation: Tally,
    pub soft_modes: Tally,
    pub retry: Tally,
    pub fire: Tally,
}

impl Effects {
    pub fn is_empty(&self) -> bool {
        *self == Effects::default()
    }

    /// The tally of one effect (zero for a part that is not tallied).
    pub fn of(&self, effect: Effect) -> Tally {
        match effect {
            Effect::MatrixCheck => self.matrix_check,
            Effect::Descent => self.descent,
            Effect::Confirmation => self.confirmation,
            Effect::SoftModes => self.soft_modes,
            Effect::Retry => self.retry,
            Effect::Fire => self.fire,
            _ => Tally::default(),
        }
    }

    /// The tally of one effect, to count into.
    pub fn tally_mut(&mut self, effect: Effect) -> Option<&mut Tally> {
        match effect {
            Effect::MatrixCheck => Some(&mut self.matrix_check),
            Effect::Descent => Some(&mut self.descent),
            Effect::Confirmation => Some(&mut self.confirmation),
            Effect::SoftModes => Some(&mut self.soft_modes),
            Effect::Retry => Some(&mut self.retry),
            Effect::Fire => Some(&mut self.fire),
            _ => None,
        }
    }

    /// Count one run of `effect` that took `md_steps`.
    pub fn count(&mut self, effect: Effect, runs: u32, md_steps: u64) {
        if let Some(t) = self.tally_mut(effect) {
            t.add(Tally { runs, md_steps });
        }
    }

    /// The MD steps that are some effect's and not the first run's own
    /// (FIRE's are a part of these).
    pub fn md_steps(&self) -> u64 {
        self.descent.md_steps + self.confirmation.md_steps + self.retry.md_steps
    }
}

impl std::ops::AddAssign for Effects {
    fn add_assign(&mut self, other: Effects) {
        for effect in Effect::TALLIED {
            if let Some(t) = self.tally_mut(effect) {
                t.add(other.of(effect));
            }
        }
    }
}

/// One line of an effect report: on how many starts an effect ran, how
/// often, and what it cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EffectLine {
    pub effect: Effect,
    /// Starts (or pixels) on which it ran at least once.
    pub starts: usize,
    /// Of these many starts.
    pub of: usize,
    /// Runs in all (eigenproblems for the matrix check).
    pub runs: u64,
    /// MD steps in all (0 for the matrix check and the soft-mode steps,
    /// whose cost is in the retries they lead to).
    pub md_steps: u64,
    /// Its MD steps over all MD steps of the starts.
    pub share_of_md_steps: f64,
}

impl EffectLine {
    /// One line per tallied effect over `runs` (each trajectory's effects
    /// and MD steps), every effect listed, those that never ran too.
    pub fn report<'a>(runs: impl IntoIterator<Item = (&'a Effects, u64)>) -> Vec<EffectLine> {
        let mut lines: Vec<EffectLine> = Effect::TALLIED
            .iter()
            .map(|&effect| EffectLine {
                effect,
                starts: 0,
                of: 0,
                runs: 0,
                md_steps: 0,
                share_of_md_steps: 0.0,
            })
            .collect();
        let mut all_steps = 0u128;
        let mut count = 0;
        for (effects, md_steps) in runs {
            count += 1;
            all_steps += md_steps as u128;
            for line in &mut lines {
                let t = effects.of(line.effect);
                if t.runs > 0 {
                    line.starts += 1;
                }
                line.runs += t.runs as u64;
                line.md_steps += t.md_steps;
            }
        }
        for line in &mut lines {
            line.of = count;
            if all_steps > 0 {
                line.share_of_md_steps = line.md_steps as f64 / all_steps as f64;
            }
        }
        lines
    }

    /// `effect: ran on S of N starts, R runs, M MD steps (P% of all)`.
    pub fn describe(&self) -> String {
        let steps = if self.md_steps > 0 {
            format!(
                ", {:.3e} MD steps ({:.1}% of all)",
                self.md_steps as f64,
                100.0 * self.share_of_md_steps
            )
        } else {
            String::new()
        };
        format!(
            "{}: ran on {} of {} starts, {} {}{steps}",
            self.effect,
            self.starts,
            self.of,
            self.runs,
            self.effect.unit()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every tally is written, zero or not, and reads back; a record from
    /// before the tallies (`{}`) reads as none; a stray key is refused.
    #[test]
    fn every_tally_is_written_and_read_back() {
        let mut e = Effects::default();
        e.count(Effect::Descent, 2, 1000);
        e.count(Effect::MatrixCheck, 3, 0);
        let text = serde_json::to_string(&e).unwrap();
        for effect in Effect::TALLIED {
            let key = format!("\"{}\"", effect.name().replace('-', "_"));
            assert!(text.contains(&key), "{key} missing from {text}");
        }
        assert_eq!(serde_json::from_str::<Effects>(&text).unwrap(), e);
        assert_eq!(
            serde_json::from_str::<Effects>("{}").unwrap(),
            Effects::default()
        );
        assert!(serde_json::from_str::<Effects>(r#"{"nonsense":{}}"#).is_err());
    }

    /// The page's workers send results as postcard, which has no field
    /// names: a field skipped when zero once shifted every byte after it
    /// ("a Web Worker's answer does not decode"). Mixed zero and non-zero
    /// tallies must survive it.
    #[test]
    fn tallies_survive_a_format_without_field_names() {
        let mut e = Effects::default();
        e.count(Effect::Retry, 1, 600);
        e.count(Effect::Fire, 4, 70);
        let bytes = postcard::to_allocvec(&(e, 7u32, Effects::default(), 9u64)).unwrap();
        let back: (Effects, u32, Effects, u64) = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, (e, 7, Effects::default(), 9));
    }

    #[test]
    fn the_report_counts_starts_runs_and_shares() {
        let mut a = Effects::default();
        a.count(Effect::Descent, 2, 300);
        let mut b = Effects::default();
        b.count(Effect::Descent, 1, 100);
        b.count(Effect::Retry, 1, 600);
        let none = Effects::default();
        let lines = EffectLine::report([(&a, 1000), (&b, 1000), (&none, 2000)]);
        let descent = lines.iter().find(|l| l.effect == Effect::Descent).unwrap();
        assert_eq!((descent.starts, descent.of, descent.runs), (2, 3, 3));
        assert_eq!(descent.md_steps, 400);
        assert!((descent.share_of_md_steps - 0.1).abs() < 1e-12);
        let retry = lines.iter().find(|l| l.effect == Effect::Retry).unwrap();
        assert_eq!((retry.starts, retry.md_steps), (1, 600));
        assert_eq!(lines.len(), Effect::TALLIED.len());
        let mut sum = a;
        sum += b;
        assert_eq!(
            sum.descent,
            Tally {
                runs: 3,
                md_steps: 400
            }
        );
        assert_eq!(sum.md_steps(), 1000);
    }
}
