use std::collections::BTreeMap;
use std::path::Path;

use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use super::{CheckpointError, Result};

/// Named f32 tensors: name -> (shape, row-major data). Names are the stable parameter names the
/// network documents (e.g. `distance.layers.0.weight`).
pub type TensorMap = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

/// Check shapes against data lengths and that every value is finite.
pub(crate) fn check(tensors: &TensorMap) -> Result<()> {
    for (name, (shape, data)) in tensors {
        let bad = |problem: String| Err(CheckpointError::BadTensor { name: name.clone(), problem });
        let n: usize = shape.iter().product();
        if n != data.len() {
            return bad(format!("shape {shape:?} holds {n} values but {} are given", data.len()));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return bad(format!("value {i} is {}", data[i]));
        }
    }
    Ok(())
}

/// The safetensors bytes of `tensors` (all F32, little-endian).
pub(crate) fn encode(tensors: &TensorMap) -> Result<Vec<u8>> {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(n, (s, d))| (n.clone(), s.clone(), d.iter().flat_map(|v| v.to_le_bytes()).collect()))
        .collect();
    let views = bytes
        .iter()
        .map(|(n, s, b)| {
            TensorView::new(Dtype::F32, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| CheckpointError::BadTensor { name: n.clone(), problem: e.to_string() })
        })
        .collect::<Result<Vec<_>>>()?;
    safetensors::serialize(views, &None)
        .map_err(|e| CheckpointError::BadTensor { name: "<all>".into(), problem: e.to_string() })
}

/// Tensors back from safetensors bytes read from `path`; only finite F32 tensors are accepted.
pub(crate) fn decode(bytes: &[u8], path: &Path) -> Result<TensorMap> {
    let bad = |problem: String| CheckpointError::Tensors { path: path.to_path_buf(), problem };
    let st = SafeTensors::deserialize(bytes).map_err(|e| bad(e.to_string()))?;
    let mut out = TensorMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(bad(format!("tensor '{name}' is {:?}, not F32", view.dtype())));
        }
        let data: Vec<f32> = view.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        out.insert(name, (view.shape().to_vec(), data));
    }
    check(&out).map_err(|e| bad(e.to_string()))?;
    Ok(out)
}
