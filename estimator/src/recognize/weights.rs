//! Network weights as safetensors: one f32 tensor per parameter block (names and shapes of
//! [`Arch::tensors`]) and the architecture and class names as JSON in the metadata.

use std::collections::HashMap;

use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use super::RecognizeError;
use super::net::{Arch, Net};

/// Serialize a network (and free-form `info`, e.g. how it was trained).
pub fn to_safetensors(
    net: &Net,
    classes: &[&str],
    info: &[(&str, String)],
) -> Result<Vec<u8>, RecognizeError> {
    let offs = net.offsets();
    let bytes: Vec<Vec<u8>> = offs
        .iter()
        .map(|&(o, len)| {
            net.params[o..o + len]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect()
        })
        .collect();
    let mut views = Vec::new();
    for ((name, shape), data) in net.arch.tensors().into_iter().zip(&bytes) {
        let view = TensorView::new(Dtype::F32, shape, data)
            .map_err(|e| RecognizeError::Weights(format!("tensor {name}: {e}")))?;
        views.push((name, view));
    }
    let mut meta = HashMap::new();
    meta.insert(
        "arch".to_string(),
        serde_json::to_string(&net.arch).map_err(|e| RecognizeError::Weights(e.to_string()))?,
    );
    meta.insert("classes".to_string(), classes.join(","));
    for (k, v) in info {
        meta.insert((*k).to_string(), v.clone());
    }
    let bytes = safetensors::serialize(views, Some(meta))
        .map_err(|e| RecognizeError::Weights(e.to_string()))?;
    canonical_header(&bytes)
}

/// The same file with its JSON header's keys sorted: `safetensors` writes the metadata from a
/// `HashMap`, whose order changes from run to run, so the same network would give different
/// bytes. The tensor data and its offsets (relative to the end of the header) are untouched; the
/// header is padded with spaces to a multiple of 8 bytes as `safetensors` does.
fn canonical_header(bytes: &[u8]) -> Result<Vec<u8>, RecognizeError> {
    let bad = |m: &str| RecognizeError::Weights(format!("serialized file: {m}"));
    let len_bytes: [u8; 8] = bytes
        .get(..8)
        .and_then(|b| b.try_into().ok())
        .ok_or_else(|| bad("too short"))?;
    let n = usize::try_from(u64::from_le_bytes(len_bytes)).map_err(|_| bad("header too long"))?;
    let header = bytes
        .get(8..8 + n)
        .ok_or_else(|| bad("header past the end"))?;
    let value: serde_json::Value =
        serde_json::from_slice(header).map_err(|e| bad(&e.to_string()))?;
    fn sorted(v: serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Object(m) => {
                let b: std::collections::BTreeMap<String, serde_json::Value> =
                    m.into_iter().map(|(k, v)| (k, sorted(v))).collect();
                serde_json::Value::Object(b.into_iter().collect())
            }
            serde_json::Value::Array(a) => {
                serde_json::Value::Array(a.into_iter().map(sorted).collect())
            }
            other => other,
        }
    }
    let mut text = serde_json::to_string(&sorted(value)).map_err(|e| bad(&e.to_string()))?;
    while text.len() % 8 != 0 {
        text.push(' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + bytes.len() - 8 - n);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(&bytes[8 + n..]);
    Ok(out)
}

/// A loaded network with its class names and metadata.
pub type Loaded = (Net, Vec<String>, HashMap<String, String>);

/// Load a network; returns it with its class names and metadata.
pub fn from_safetensors(bytes: &[u8]) -> Result<Loaded, RecognizeError> {
    let bad = |m: String| RecognizeError::Weights(m);
    let st =
        SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let arch: Arch = serde_json::from_str(
        meta.get("arch")
            .ok_or_else(|| bad("metadata has no `arch`".into()))?,
    )
    .map_err(|e| bad(format!("metadata `arch`: {e}")))?;
    arch.validate()
        .map_err(|e| bad(format!("metadata `arch`: {e}")))?;
    let classes: Vec<String> = meta
        .get("classes")
        .map(|c| c.split(',').map(str::to_string).collect())
        .unwrap_or_default();
    if classes.len() != arch.classes {
        return Err(bad(format!(
            "{} class names for {} outputs",
            classes.len(),
            arch.classes
        )));
    }
    let mut net = Net::zeros(arch);
    let offs = net.offsets();
    for ((name, shape), (o, len)) in net.arch.tensors().into_iter().zip(offs) {
        let t = st
            .tensor(&name)
            .map_err(|e| bad(format!("tensor {name}: {e}")))?;
        if t.dtype() != Dtype::F32 || t.shape() != shape.as_slice() {
            return Err(bad(format!(
                "tensor {name}: want f32 {shape:?}, found {:?} {:?}",
                t.dtype(),
                t.shape()
            )));
        }
        for (dst, chunk) in net.params[o..o + len]
            .iter_mut()
            .zip(t.data().chunks_exact(4))
        {
            *dst = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
        if net.params[o..o + len].iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("tensor {name} holds a non-finite value")));
        }
    }
    Ok((net, classes, meta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn round_trip_keeps_every_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let net = Net::init(Arch::gcnn(3), &mut rng);
        let bytes = to_safetensors(&net, &["a", "b", "c"], &[("seed", "3".into())]).unwrap();
        let (back, classes, meta) = from_safetensors(&bytes).unwrap();
        assert_eq!(back.params, net.params);
        assert_eq!(back.arch, net.arch);
        assert_eq!(classes, ["a", "b", "c"]);
        assert_eq!(meta.get("seed").map(String::as_str), Some("3"));
        assert!(from_safetensors(b"not a file").is_err());
        // the same network gives the same bytes (the metadata comes from a HashMap, whose order
        // differs between instances)
        let info: Vec<(&str, String)> = ["seed", "epochs", "trained_by", "mnist_digits", "x", "y"]
            .iter()
            .map(|k| (*k, k.to_uppercase()))
            .collect();
        let first = to_safetensors(&net, &["a", "b", "c"], &info).unwrap();
        for _ in 0..8 {
            assert_eq!(
                to_safetensors(&net, &["a", "b", "c"], &info).unwrap(),
                first
            );
        }
        assert_eq!(from_safetensors(&first).unwrap().0.params, net.params);
    }
}
