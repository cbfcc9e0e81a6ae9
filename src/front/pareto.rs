//! The Pareto front of settings measured by time and error.

/// Which of `points` (`(seconds, error)`) lie on the front: a point is on it when no other point is at least as
/// fast and at least as accurate while strictly better in one of the two (so equal points are on it together). A
/// point with a non-finite time or error is never on the front and dominates nothing.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let finite = |&(t, e): &(f64, f64)| t.is_finite() && e.is_finite();
    points
        .iter()
        .map(|p| {
            finite(p)
                && !points.iter().filter(|q| finite(q)).any(|q| q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_made_set_keeps_exactly_its_undominated_points() {
        let points = [
            (1.0, 10.0),     // fastest: on
            (2.0, 5.0),      // on
            (2.0, 6.0),      // as fast as (2, 5) and worse: off
            (3.0, 5.0),      // slower than (2, 5), no better: off
            (4.0, 1.0),      // on
            (4.0, 1.0),      // its twin: on as well
            (5.0, 0.5),      // most accurate: on
            (6.0, 2.0),      // dominated by (4, 1): off
            (0.5, f64::NAN), // no error: off, and it does not push (1, 10) off
            (f64::INFINITY, 0.0),
        ];
        let want = [true, true, false, false, true, true, true, false, false, false];
        assert_eq!(pareto_front(&points), want);
        assert_eq!(pareto_front(&[]), Vec::<bool>::new());
        assert_eq!(pareto_front(&[(1.0, 1.0)]), [true]);
    }
}
