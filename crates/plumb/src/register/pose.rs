//! Choosing among candidate poses: a near-symmetric plan registers equally well turned round,
//! and the points alone cannot tell those poses apart, so each is carried through the stages
//! that use the design's detail and the one under which most design surfaces are found wins.

use super::Registration;

/// The candidate under which `found` counts the most after `place`: the earliest on a tie, and
/// candidates come best-registered first. `None` when there is no candidate.
pub fn best_pose<P>(
    candidates: Vec<Registration>,
    mut place: impl FnMut(&Registration) -> P,
    found: impl Fn(&P) -> usize,
) -> Option<(Registration, P)> {
    let mut best: Option<(Registration, P, usize)> = None;
    for reg in candidates {
        let placed = place(&reg);
        let n = found(&placed);
        if best.as_ref().is_none_or(|(_, _, b)| n > *b) {
            best = Some((reg, placed, n));
        }
    }
    best.map(|(r, p, _)| (r, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Isometry3;

    fn reg(iterations: usize) -> Registration {
        Registration {
            transform: Isometry3::identity(),
            local_transform: Isometry3::identity(),
            rmse_m: 0.0,
            fitness: 1.0,
            inlier_distance_m: 0.05,
            iterations,
            candidates_tried: 1,
        }
    }

    #[test]
    fn most_found_wins_and_the_first_on_a_tie() {
        let regs = vec![reg(0), reg(1), reg(2), reg(3)];
        let found = [5usize, 9, 9, 2];
        let mut placed = Vec::new();
        let (r, p) = best_pose(
            regs,
            |r| {
                placed.push(r.iterations);
                found[r.iterations]
            },
            |&n| n,
        )
        .unwrap();
        assert_eq!((r.iterations, p), (1, 9));
        // Every candidate is placed, in order.
        assert_eq!(placed, [0, 1, 2, 3]);
        assert!(best_pose(Vec::new(), |_| 0, |&n| n).is_none());
    }
}
