//! Parameters and the optimiser to and from checkpoint tensors: one place for every task.

use super::{AdamState, CheckpointError, Result, TensorMap};
use nsr_autodiff::ParamSet;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use std::path::Path;

/// Every parameter as a named tensor (`[rows, cols]`, row-major).
pub fn param_tensors(params: &ParamSet<f32>) -> TensorMap {
    params.iter().map(|p| (p.name().to_string(), tensor(p.value()))).collect()
}

/// Sets every parameter of `params` from `tensors` (read from the checkpoint at `path`), which must hold each name
/// with the parameter's shape; tensors the set does not name are ignored.
pub fn load_params(params: &mut ParamSet<f32>, tensors: &TensorMap, path: &Path) -> Result<()> {
    let names: Vec<String> = params.iter().map(|p| p.name().to_string()).collect();
    for name in names {
        let value = array(tensors, &name, path)?;
        params.set(&name, value).map_err(|e| mismatch(path, format!("tensor `{name}`: {e}")))?;
    }
    Ok(())
}

/// Adam's scalars and its moments (`m.<param>`, `v.<param>`; none before its first step).
pub fn adam_state(adam: &Adam<f32>, params: &ParamSet<f32>) -> (AdamState, TensorMap) {
    let (m, v) = adam.moments();
    let mut moments = TensorMap::new();
    for (k, p) in params.iter().enumerate() {
        for (prefix, list) in [("m", m), ("v", v)] {
            if let Some(a) = list.get(k) {
                moments.insert(format!("{prefix}.{}", p.name()), tensor(a));
            }
        }
    }
    let steps = u32::try_from(adam.steps()).expect("Adam's step count is never negative");
    (AdamState { steps, lr: adam.lr, beta1: adam.beta1, beta2: adam.beta2, eps: adam.eps }, moments)
}

/// An Adam that continues from `state` and `moments` for `params` (the learning rate is the caller's to set).
pub fn restore_adam(state: &AdamState, moments: &TensorMap, params: &ParamSet<f32>, path: &Path) -> Result<Adam<f32>> {
    let mut adam = Adam::new(state.lr);
    (adam.beta1, adam.beta2, adam.eps) = (state.beta1, state.beta2, state.eps);
    if state.steps == 0 {
        return Ok(adam);
    }
    let take = |prefix: &str| -> Result<Vec<Array2<f32>>> {
        params
            .iter()
            .map(|p| {
                let name = format!("{prefix}.{}", p.name());
                let a = array(moments, &name, path)?;
                if a.dim() != p.value().dim() {
                    return Err(mismatch(path, format!("optimiser tensor `{name}` has the wrong shape")));
                }
                Ok(a)
            })
            .collect()
    };
    let steps = i32::try_from(state.steps).map_err(|_| mismatch(path, "Adam's step count overflows".into()))?;
    adam.restore(steps, take("m")?, take("v")?);
    Ok(adam)
}

fn tensor(a: &Array2<f32>) -> (Vec<usize>, Vec<f32>) {
    (vec![a.nrows(), a.ncols()], a.iter().copied().collect())
}

/// Tensor `name` of `tensors` as a 2-D array.
fn array(tensors: &TensorMap, name: &str, path: &Path) -> Result<Array2<f32>> {
    let (shape, data) = tensors.get(name).ok_or_else(|| mismatch(path, format!("no tensor `{name}`")))?;
    match shape[..] {
        [rows, cols] => Array2::from_shape_vec((rows, cols), data.clone())
            .map_err(|e| mismatch(path, format!("tensor `{name}`: {e}"))),
        _ => Err(mismatch(path, format!("tensor `{name}` is not 2-D (shape {shape:?})"))),
    }
}

fn mismatch(path: &Path, problem: String) -> CheckpointError {
    CheckpointError::Mismatch { path: path.to_path_buf(), problem }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ParamSet<f32> {
        let mut p = ParamSet::new();
        p.add("w", Array2::from_shape_fn((2, 3), |(i, j)| (i * 3 + j) as f32)).unwrap();
        p.add("b", Array2::from_elem((1, 3), 0.5)).unwrap();
        p
    }

    #[test]
    fn parameters_and_adam_round_trip() {
        let path = Path::new("ckpt");
        let mut p = params();
        let mut adam = Adam::new(0.01);
        for q in p.iter_mut() {
            q.grad_mut().fill(0.25);
        }
        adam.step(&mut p);
        let (state, moments) = adam_state(&adam, &p);
        assert_eq!((state.steps, state.lr), (1, 0.01));
        assert_eq!(moments.len(), 4);
        let mut q = params();
        load_params(&mut q, &param_tensors(&p), path).unwrap();
        assert_eq!(q.get("w").unwrap().value(), p.get("w").unwrap().value());
        // The restored optimiser takes the same next step as the original.
        let mut again = restore_adam(&state, &moments, &q, path).unwrap();
        adam.step(&mut p);
        for r in q.iter_mut() {
            r.grad_mut().fill(0.25);
        }
        again.step(&mut q);
        assert_eq!(q.get("b").unwrap().value(), p.get("b").unwrap().value());
    }

    #[test]
    fn mismatches_name_the_tensor() {
        let path = Path::new("ckpt");
        let mut small = ParamSet::new();
        small.add("w", Array2::zeros((1, 1))).unwrap();
        let e = load_params(&mut small, &param_tensors(&params()), path).unwrap_err().to_string();
        assert!(e.contains("tensor `w`"), "{e}");
        let e = load_params(&mut params(), &TensorMap::new(), path).unwrap_err().to_string();
        assert!(e.contains("no tensor `w`"), "{e}");
        let state = AdamState { steps: 3, lr: 0.1, beta1: 0.9, beta2: 0.999, eps: 1e-8 };
        let e = restore_adam(&state, &TensorMap::new(), &params(), path).err().expect("no moments").to_string();
        assert!(e.contains("no tensor `m.w`"), "{e}");
    }
}
