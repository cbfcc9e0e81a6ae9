//! Reverse mode: walk the tape from the outputs back to the inputs.

use crate::tape::Ctx;
use crate::{Error, Real, Result, Var};
use ndarray::Array2;
use std::rc::Rc;

/// Gradients of the sum of `outputs` (each 1x1) with respect to each of `inputs`.
///
/// With `create_graph` the backward pass is recorded on the tape, so the returned gradients are
/// tracked and can be differentiated again (the eikonal loss needs this). Without it the
/// backward pass only computes values. An input the outputs do not depend on gets zeros.
pub fn grad<T: Real>(outputs: &[&Var<T>], inputs: &[&Var<T>], create_graph: bool) -> Result<Vec<Var<T>>> {
    let mut seeds = Vec::with_capacity(outputs.len());
    for (index, out) in outputs.iter().enumerate() {
        if out.shape() != (1, 1) {
            return Err(Error::NonScalarOutput { index, shape: out.shape() });
        }
        seeds.push(Array2::ones((1, 1)));
    }
    grad_with_seeds(outputs, seeds, inputs, create_graph)
}

/// Vector-Jacobian products: gradients of `sum_k <seeds[k], outputs[k]>` with respect to `inputs`.
pub fn grad_with_seeds<T: Real>(
    outputs: &[&Var<T>],
    seeds: Vec<Array2<T>>,
    inputs: &[&Var<T>],
    create_graph: bool,
) -> Result<Vec<Var<T>>> {
    if outputs.len() != seeds.len() {
        return Err(Error::SeedCount { outputs: outputs.len(), seeds: seeds.len() });
    }
    for (index, (out, seed)) in outputs.iter().zip(&seeds).enumerate() {
        if out.shape() != seed.dim() {
            return Err(Error::SeedShape { index, seed: seed.dim(), output: out.shape() });
        }
    }
    let Some(tape) = outputs.iter().chain(inputs).next().map(|v| v.tape.clone()) else {
        return Ok(Vec::new());
    };
    if outputs.iter().chain(inputs).any(|v| !v.tape.same(&tape)) {
        return Err(Error::ForeignTape);
    }
    let zeros = |v: &Var<T>| tape.constant(Array2::zeros(v.shape()));
    let input_ids: Vec<usize> = inputs.iter().filter_map(|v| v.id).collect();
    let end = outputs.iter().filter_map(|v| v.id).max().map(|m| m + 1).unwrap_or(0);
    let Some(start) = input_ids.iter().copied().min().filter(|&s| s < end) else {
        return Ok(inputs.iter().map(|v| zeros(v)).collect());
    };

    // needs[i]: node i depends on some input, so gradient must flow through it.
    let mut needs = vec![false; end];
    {
        let nodes = tape.inner.nodes.borrow();
        for &id in &input_ids {
            if id < end {
                needs[id] = true;
            }
        }
        for i in start..end {
            if !needs[i] {
                needs[i] = nodes[i].inputs.iter().any(|(p, _)| p.is_some_and(|p| p >= start && needs[p]));
            }
        }
    }

    let _recording = tape.set_recording(create_graph);
    let mut grads: Vec<Option<Var<T>>> = vec![None; end];
    for (out, seed) in outputs.iter().zip(seeds) {
        if let Some(id) = out.id {
            let seed = tape.constant(seed);
            accumulate(&mut grads[id], seed);
        }
    }
    let mut is_input = vec![false; end];
    for &id in &input_ids {
        if id < end {
            is_input[id] = true;
        }
    }
    let mut results: Vec<Option<Var<T>>> = vec![None; end];
    for i in (start..end).rev() {
        if !needs[i] {
            continue;
        }
        let Some(g) = grads[i].take() else { continue };
        if is_input[i] {
            results[i] = Some(g.clone());
        }
        let (node_inputs, value, backward) = {
            let nodes = tape.inner.nodes.borrow();
            let node = &nodes[i];
            let Some(backward) = node.backward.clone() else { continue };
            (node.inputs.clone(), Rc::clone(&node.value), backward)
        };
        let ctx = Ctx { tape: &tape, inputs: &node_inputs, value: &value, id: i, grad: &g, needs: &needs };
        let input_grads = backward(&ctx);
        debug_assert_eq!(input_grads.len(), node_inputs.len());
        for ((pid, pval), pg) in node_inputs.iter().zip(input_grads) {
            let (Some(pid), Some(pg)) = (pid, pg) else { continue };
            if !needs[*pid] {
                continue;
            }
            assert_eq!(pg.shape(), pval.dim(), "backward rule of node {i} returned a gradient of the wrong shape");
            accumulate(&mut grads[*pid], pg);
        }
    }
    Ok(inputs
        .iter()
        .map(|v| v.id.filter(|&id| id < end).and_then(|id| results[id].clone()).unwrap_or_else(|| zeros(v)))
        .collect())
}

fn accumulate<T: Real>(slot: &mut Option<Var<T>>, g: Var<T>) {
    *slot = Some(match slot.take() {
        Some(old) => old.add(&g),
        None => g,
    });
}
