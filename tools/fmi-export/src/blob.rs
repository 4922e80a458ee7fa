//! The byte format of a serialized FMU state: a header that says which FMU and which version
//! wrote it, the bincode payload, and a checksum, so that a truncated, corrupted or foreign
//! blob is refused with a message instead of being misread.
//!
//! Layout (little endian): magic "EVSIMFMU" | format u32 | guid length u16 | guid bytes |
//! payload length u64 | payload | FNV-1a 64 of everything before.

use crate::hash::fnv1a;
use bincode::Options;
use serde::{de::DeserializeOwned, Serialize};

const MAGIC: &[u8; 8] = b"EVSIMFMU";
/// 2: the models' outputs are no longer part of a state (they are recomputed from it).
pub const FORMAT_VERSION: u32 = 2;
/// Refuse payloads larger than this: nothing of ours comes near, and it bounds allocation.
const MAX_PAYLOAD: u64 = 64 << 20;

fn codec() -> impl Options {
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .with_little_endian()
        .with_limit(MAX_PAYLOAD)
}

pub fn encode<T: Serialize>(guid: &str, value: &T) -> Result<Vec<u8>, String> {
    let payload = codec()
        .serialize(value)
        .map_err(|e| format!("cannot serialize the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(payload.len() + guid.len() + 40);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u16).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(out)
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                format!(
                    "serialized FMU state is truncated: {} bytes, ends inside the {what}",
                    self.bytes.len()
                )
            })?;
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
}

pub fn decode<T: DeserializeOwned>(guid: &str, bytes: &[u8]) -> Result<T, String> {
    let mut r = Reader { bytes, pos: 0 };
    if r.take(MAGIC.len(), "header")? != MAGIC {
        return Err(
            "serialized FMU state has no valid header: not written by an FMU of this family".into(),
        );
    }
    let format = u32::from_le_bytes(r.array("format version")?);
    if format != FORMAT_VERSION {
        return Err(format!(
            "serialized FMU state has format version {format}, this FMU reads version {FORMAT_VERSION}"
        ));
    }
    let guid_len = u16::from_le_bytes(r.array("GUID length")?) as usize;
    let blob_guid = String::from_utf8_lossy(r.take(guid_len, "GUID")?).into_owned();
    let payload_len = u64::from_le_bytes(r.array("payload length")?);
    if payload_len > MAX_PAYLOAD {
        return Err(format!(
            "serialized FMU state claims a payload of {payload_len} bytes: corrupted"
        ));
    }
    let payload = r.take(payload_len as usize, "payload")?;
    let body_end = r.pos;
    let sum = u64::from_le_bytes(r.array("checksum")?);
    if r.pos != bytes.len() {
        return Err(format!(
            "serialized FMU state has {} trailing bytes after its checksum",
            bytes.len() - r.pos
        ));
    }
    if fnv1a(&bytes[..body_end]) != sum {
        return Err("serialized FMU state fails its checksum: corrupted".into());
    }
    if blob_guid != guid {
        return Err(format!(
            "serialized FMU state belongs to the FMU with GUID {blob_guid}, not to this one ({guid})"
        ));
    }
    codec()
        .deserialize(payload)
        .map_err(|e| format!("serialized FMU state cannot be decoded: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let value = (1.5f64, vec![1u32, 2, 3], String::from("x"));
        let blob = encode("{g1}", &value).unwrap();
        let back: (f64, Vec<u32>, String) = decode("{g1}", &blob).unwrap();
        assert_eq!(back, value);

        let err = decode::<(f64, Vec<u32>, String)>("{g2}", &blob).unwrap_err();
        assert!(err.contains("GUID {g1}"), "{err}");
        for cut in [0, 5, 12, blob.len() - 1] {
            let err = decode::<(f64, Vec<u32>, String)>("{g1}", &blob[..cut]).unwrap_err();
            assert!(
                err.contains("truncated") || err.contains("header"),
                "{cut}: {err}"
            );
        }
        let mut bad = blob.clone();
        let mid = bad.len() / 2 + 4;
        bad[mid] ^= 0x40;
        let err = decode::<(f64, Vec<u32>, String)>("{g1}", &bad).unwrap_err();
        assert!(
            err.contains("checksum") || err.contains("corrupted"),
            "{err}"
        );
        let err = decode::<(f64, Vec<u32>, String)>("{g1}", b"not a state at all").unwrap_err();
        assert!(err.contains("header"), "{err}");
    }
}
