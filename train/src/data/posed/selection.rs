//! Which views train and which are held out: the holdout first (every K-th view of the file), then `num_views`
//! drawn once, with the seed, from what remains. Both sets are file indices, sorted, so a summary can list them.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::Serialize;

use crate::data::DataErrorKind;

/// The file indices (positions in `frames`) of the training and the held-out views, each sorted ascending.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ViewSelection {
    /// Views to train on.
    pub train: Vec<usize>,
    /// Views held out for evaluation (empty without `holdout_every`).
    pub held_out: Vec<usize>,
}

impl ViewSelection {
    /// Split `frames` views: indices `0, K, 2K, ...` are held out when `holdout_every = Some(K)` (K >= 2), then
    /// `num_views` of the rest are drawn without replacement by a PCG64 seeded with `seed` (all of them when `None`).
    pub fn new(
        frames: usize,
        holdout_every: Option<usize>,
        num_views: Option<usize>,
        seed: u64,
    ) -> Result<Self, DataErrorKind> {
        check_counts(holdout_every, num_views)?;
        let bad = |name, problem: String| Err(DataErrorKind::Option { name, problem });
        let (held_out, rest): (Vec<usize>, Vec<usize>) =
            (0..frames).partition(|i| holdout_every.is_some_and(|k| i % k == 0));
        if rest.is_empty() {
            let k = holdout_every.unwrap_or(0);
            return bad("holdout_every", format!("{k} holds out all {frames} views, leaving nothing to train on"));
        }
        let train = match num_views {
            None => rest,
            Some(n) if n > rest.len() => {
                let held = if held_out.is_empty() { String::new() } else { format!(", {} held out", held_out.len()) };
                return bad(
                    "num_views",
                    format!("expected 1..={} (the training views: {frames} in the file{held}), got {n}", rest.len()),
                );
            }
            Some(n) => {
                let mut rng = Pcg64::seed_from_u64(seed);
                let mut picked: Vec<usize> =
                    rand::seq::index::sample(&mut rng, rest.len(), n).into_iter().map(|k| rest[k]).collect();
                picked.sort_unstable();
                picked
            }
        };
        Ok(Self { train, held_out })
    }
}

/// The checks on the view counts that need no file: a holdout period of at least 2 and at least one view.
pub(crate) fn check_counts(holdout_every: Option<usize>, num_views: Option<usize>) -> Result<(), DataErrorKind> {
    let problem = match (holdout_every, num_views) {
        (Some(0), _) => ("holdout_every", "expected at least 2 (or none), got 0"),
        (Some(1), _) => ("holdout_every", "1 holds out every view, leaving nothing to train on (expected at least 2)"),
        (_, Some(0)) => ("num_views", "expected at least 1 (or none, for every view), got 0"),
        _ => return Ok(()),
    };
    Err(DataErrorKind::Option { name: problem.0, problem: problem.1.into() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_holdout_keeps_seventy_of_eighty() {
        let s = ViewSelection::new(80, Some(8), None, 0).unwrap();
        assert_eq!(s.held_out, (0..80).step_by(8).collect::<Vec<_>>());
        assert_eq!(s.train.len(), 70);
        assert!(s.train.iter().all(|i| i % 8 != 0));
        let none = ViewSelection::new(5, None, None, 0).unwrap();
        assert_eq!((none.train, none.held_out), (vec![0, 1, 2, 3, 4], vec![]));
    }

    #[test]
    fn num_views_draws_from_the_rest_by_seed() {
        let a = ViewSelection::new(80, Some(8), Some(10), 3).unwrap();
        assert_eq!(a.train.len(), 10);
        assert!(a.train.windows(2).all(|w| w[0] < w[1]), "sorted and distinct: {:?}", a.train);
        assert!(a.train.iter().all(|i| !a.held_out.contains(i)), "disjoint from the held-out views");
        assert_eq!(a, ViewSelection::new(80, Some(8), Some(10), 3).unwrap(), "same seed, same views");
        assert_ne!(a.train, ViewSelection::new(80, Some(8), Some(10), 4).unwrap().train, "another seed, other views");
        // All of the rest is a permutation drawn and sorted: the same set as no num_views.
        assert_eq!(ViewSelection::new(9, Some(3), Some(6), 1).unwrap().train, [1, 2, 4, 5, 7, 8]);
    }

    #[test]
    fn counts_that_leave_nothing_are_errors() {
        let err = |f, k, n| ViewSelection::new(f, k, n, 0).unwrap_err().to_string();
        assert_eq!(
            err(80, Some(8), Some(71)),
            "option `num_views`: expected 1..=70 (the training views: 80 in the file, 10 held out), got 71"
        );
        assert_eq!(
            err(3, None, Some(4)),
            "option `num_views`: expected 1..=3 (the training views: 3 in the file), got 4"
        );
        assert_eq!(
            err(1, Some(2), None),
            "option `holdout_every`: 2 holds out all 1 views, leaving nothing to train on"
        );
        assert_eq!(
            err(4, Some(1), None),
            "option `holdout_every`: 1 holds out every view, leaving nothing to train on (expected at least 2)"
        );
        assert_eq!(err(4, Some(0), None), "option `holdout_every`: expected at least 2 (or none), got 0");
        assert_eq!(err(4, None, Some(0)), "option `num_views`: expected at least 1 (or none, for every view), got 0");
    }
}
