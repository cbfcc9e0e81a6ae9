//! The fused inference path against the generic tape.

#[path = "fused_forward_support/mod.rs"]
mod support;

#[test]
fn fused_mlp_matches_tape() {
    support::forward_matches_tape();
}

#[test]
fn fused_mlp_matches_tape_on_one_and_three_workers() {
    for threads in [1, 3] {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(support::forward_matches_tape);
    }
}
