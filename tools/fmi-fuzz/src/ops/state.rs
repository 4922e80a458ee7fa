//! FMU states: get, set, free, serialize, deserialize; own, foreign, freed, truncated,
//! corrupted and forged ones.

use crate::dist::fnv1a;
use crate::oracle::*;
use crate::rng::Rng;
use crate::seq::Seq;
use fmi_import::{FATAL, OK};
use fmi_sys::fmi2::*;

/// A blob with one payload byte changed and the checksum recomputed (layout of
/// tools/fmi-export/src/blob.rs): it passes every integrity check and reaches the decoder.
pub(crate) fn forge(blob: &[u8], rng: &mut Rng) -> Option<Vec<u8>> {
    let guid_len = u16::from_le_bytes(blob.get(12..14)?.try_into().ok()?) as usize;
    let payload_start = 14 + guid_len + 8;
    let payload_len = blob.len().checked_sub(payload_start + 8)?;
    if payload_len == 0 {
        return None;
    }
    let mut out = blob.to_vec();
    let at = payload_start + rng.below(payload_len);
    out[at] = match rng.below(4) {
        0 => out[at] ^ (1 << rng.below(8)),
        1 => 0xff,
        2 => 0,
        _ => rng.next_u64() as u8,
    };
    let body = out.len() - 8;
    let sum = fnv1a(&out[..body]);
    out[body..].copy_from_slice(&sum.to_le_bytes());
    Some(out)
}

pub(crate) struct Blob {
    pub(crate) bytes: Vec<u8>,
    pub(crate) snap: Snap,
}

impl Seq<'_> {
    // ---- FMU states ------------------------------------------------------------------------------

    /// A handle to pass: own live ones mostly, sometimes another instance's, a freed one or NULL.
    pub(crate) fn pick_handle(&mut self, k: usize) -> usize {
        if self.insts[k].states.is_empty() && self.rng.chance(0.75) {
            // Most state calls need a state: take one first.
            self.op_get_state(k, true);
        }
        let own: Vec<usize> = self.insts[k].states.iter().map(|s| s.handle).collect();
        let others: Vec<usize> = self
            .insts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .flat_map(|(_, i)| i.states.iter().map(|s| s.handle))
            .collect();
        let r = self.rng.below(20);
        if r < 14 && !own.is_empty() {
            self.rng.pick(&own)
        } else if r < 16 && !others.is_empty() {
            self.rng.pick(&others)
        } else if r < 18 && !self.dead_handles.is_empty() {
            self.rng.pick(&self.dead_handles)
        } else if !own.is_empty() && r < 19 {
            self.rng.pick(&own)
        } else {
            0
        }
    }

    pub(crate) fn op_get_state(&mut self, k: usize, new: bool) {
        let into = if new || self.rng.chance(0.7) {
            0
        } else {
            self.pick_handle(k)
        };
        let null_ptr = !new && self.rng.chance(0.04);
        let inst = &self.insts[k];
        let live = into != 0 && inst.state(into).is_some();
        let want = if !inst.known() {
            if into != 0 && !live {
                Want::Error
            } else {
                Want::Any
            }
        } else if null_ptr || !inst.in_phase(MASK_FMU_STATE) || (into != 0 && !live) {
            Want::Error
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.get_fmu_state;
        let mut handle = into as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let got = self.call(12, "fmi2GetFMUstate", || unsafe { f(c, p) });
        self.check(
            k,
            &format!(
                "fmi2GetFMUstate(into {into:#x}{})",
                if null_ptr { ", NULL" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            if handle as usize != into {
                self.fail("a refused fmi2GetFMUstate changed *FMUstate".into());
            }
            return;
        }
        let h = handle as usize;
        if h == 0 {
            self.fail("fmi2GetFMUstate returned OK and a NULL state".into());
        }
        if into != 0 && h != into {
            self.fail(format!(
                "fmi2GetFMUstate into {into:#x} returned another handle {h:#x}"
            ));
        }
        let generation = self.new_generation();
        let inst = &mut self.insts[k];
        let snap = if inst.known() {
            inst.s.clone()
        } else {
            Snap::unknown(self.t)
        };
        if let Some(e) = inst.states.iter_mut().find(|s| s.handle == h) {
            e.snap = snap;
            e.generation = generation;
        } else {
            inst.states.push(StateEntry {
                handle: h,
                snap,
                generation,
            });
            self.dead_handles.retain(|&d| d != h);
        }
    }

    pub(crate) fn op_set_state(&mut self, k: usize) {
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let live = inst.state(h).map(|e| e.snap.clone());
        let want = if h == 0 || live.is_none() {
            Want::Error
        } else if !inst.known() {
            Want::Any
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.set_fmu_state;
        let got = self.call(12, "fmi2SetFMUstate", || unsafe { f(c, h as fmi2FMUstate) });
        self.check(k, &format!("fmi2SetFMUstate({h:#x})"), got, want);
        let inst = &mut self.insts[k];
        if got == FATAL {
            inst.s.phase = P::Fatal;
        }
        if got == OK {
            if let Some(snap) = live {
                inst.s = snap;
            }
        }
    }

    pub(crate) fn op_free_state(&mut self, k: usize) {
        let null_ptr = self.rng.chance(0.05);
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let live = inst.state(h).is_some();
        let want = if null_ptr || h == 0 || live {
            Want::Ok
        } else {
            Want::Error
        };
        let want = if inst.known() || want == Want::Error {
            want
        } else {
            Want::Any
        };
        let c = inst.comp;
        let f = self.t.lib.api.free_fmu_state;
        let mut handle = h as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let got = self.call(12, "fmi2FreeFMUstate", || unsafe { f(c, p) });
        self.check(
            k,
            &format!(
                "fmi2FreeFMUstate({h:#x}{})",
                if null_ptr { ", NULL pointer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got == OK && !null_ptr && h != 0 {
            if !handle.is_null() {
                self.fail("fmi2FreeFMUstate returned OK but left *FMUstate non-NULL".into());
            }
            let inst = &mut self.insts[k];
            inst.states.retain(|s| s.handle != h);
            self.dead_handles.push(h);
        } else if got != OK && handle as usize != h {
            self.fail("a refused fmi2FreeFMUstate changed *FMUstate".into());
        }
    }

    pub(crate) fn size_call(&mut self, k: usize, h: usize, null_size: bool) -> (u32, usize) {
        let c = self.insts[k].comp;
        let f = self.t.lib.api.serialized_fmu_state_size;
        let mut size = 0usize;
        let p = if null_size {
            std::ptr::null_mut()
        } else {
            &mut size as *mut usize
        };
        let got = self.call(12, "fmi2SerializedFMUstateSize", || unsafe {
            f(c, h as fmi2FMUstate, p)
        });
        (got, size)
    }

    pub(crate) fn op_serialize(&mut self, k: usize) {
        let h = self.pick_handle(k);
        let inst = &self.insts[k];
        let entry = inst.state(h).map(|e| (e.snap.clone(), e.generation));
        let allowed = inst.in_phase(MASK_FMU_STATE);
        let known = inst.known();
        let base_want = |null: bool| -> Want {
            if null || h == 0 || entry.is_none() || (known && !allowed) {
                Want::Error
            } else if !known {
                Want::Any
            } else {
                Want::Ok
            }
        };
        // Either a fresh size query, or the size of an earlier one (perhaps of another state).
        let fresh = self.rng.chance(0.75) || self.insts[k].last_size.is_none();
        let mut size_ok = true;
        let mut size = 0usize;
        if fresh {
            let null_size = self.rng.chance(0.05);
            let want = base_want(null_size);
            let (got, s) = self.size_call(k, h, null_size);
            self.check(k, &format!("fmi2SerializedFMUstateSize({h:#x})"), got, want);
            if got == FATAL {
                self.insts[k].s.phase = P::Fatal;
                return;
            }
            if got != OK {
                return;
            }
            if s == 0 || s > 64 << 20 {
                self.fail(format!("fmi2SerializedFMUstateSize = {s}"));
            }
            size = s;
            if let Some((_, generation)) = &entry {
                self.insts[k].last_size = Some((h, *generation, s));
            }
            if self.rng.chance(0.2) {
                // Only the size, this time (fmi2SerializeFMUstate may come much later).
                return;
            }
        } else if let Some((lh, lg, ls)) = self.insts[k].last_size {
            size = ls;
            size_ok = entry.as_ref().is_some_and(|(_, g)| lh == h && *g == lg);
        }
        // Sometimes a wrong size or a NULL buffer.
        let mut wrong = false;
        let mut null_buffer = false;
        match self.rng.below(12) {
            0 => {
                size = size.saturating_sub(1 + self.rng.below(8));
                wrong = true;
            }
            1 => {
                size += 1 + self.rng.below(8);
                wrong = true;
            }
            2 => null_buffer = true,
            _ => {}
        }
        let mut buffer = vec![0xa5u8; size];
        // size_ok: `size` (before any change) is known to be this state's size.
        let want = match base_want(null_buffer && size > 0) {
            Want::Ok if !size_ok => Want::OkOrError,
            Want::Ok if wrong || (null_buffer && size == 0) => Want::Error,
            w => w,
        };
        let c = self.insts[k].comp;
        let f = self.t.lib.api.serialize_fmu_state;
        let p = if null_buffer {
            std::ptr::null_mut()
        } else {
            buffer.as_mut_ptr() as *mut fmi2Byte
        };
        let got = self.call(12, "fmi2SerializeFMUstate", || unsafe {
            f(c, h as fmi2FMUstate, p, size)
        });
        self.check(
            k,
            &format!(
                "fmi2SerializeFMUstate({h:#x}, size {size}{}{})",
                if wrong { " (wrong)" } else { "" },
                if null_buffer { ", NULL buffer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            return;
        }
        if !buffer.starts_with(b"EVSIMFMU") {
            self.fail("a serialized FMU state does not start with its header".into());
        }
        if let Some((snap, _)) = entry {
            if self.blobs.len() > 12 {
                self.blobs.remove(0);
            }
            self.blobs.push(Blob {
                bytes: buffer,
                snap,
            });
        }
    }

    pub(crate) fn op_deserialize(&mut self, k: usize) {
        if self.blobs.is_empty() && self.rng.chance(0.7) {
            self.op_serialize(k);
        }
        // What to decode, and the state it must restore (None: must be refused; Unknown: forged).
        let mut expect: Option<Snap> = None;
        let mut ambiguous = false;
        let mut null_bytes = false;
        let (bytes, what): (Vec<u8>, String) = match self.rng.below(10) {
            0..=3 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                expect = Some(self.blobs[j].snap.clone());
                (self.blobs[j].bytes.clone(), "valid".into())
            }
            4 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let b = &self.blobs[j].bytes;
                let cut = self.rng.below(b.len());
                (b[..cut].to_vec(), format!("truncated to {cut}"))
            }
            5 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let mut b = self.blobs[j].bytes.clone();
                let at = self.rng.below(b.len());
                b[at] ^= 1 << self.rng.below(8);
                (b, format!("bit flipped at {at}"))
            }
            6 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let mut b = self.blobs[j].bytes.clone();
                b.extend_from_slice(&[0, 1, 2]);
                (b, "3 trailing bytes".into())
            }
            7 if !self.blobs.is_empty() => {
                let j = self.rng.below(self.blobs.len());
                let b = self.blobs[j].bytes.clone();
                match forge(&b, &mut self.rng) {
                    Some(f) => {
                        ambiguous = true;
                        expect = Some(Snap::unknown(self.t));
                        (f, "forged payload, checksum fixed".into())
                    }
                    None => (b[..1].to_vec(), "truncated to 1".into()),
                }
            }
            8 if !self.foreign.blobs.is_empty() => {
                let j = self.rng.below(self.foreign.blobs.len());
                (self.foreign.blobs[j].clone(), "another FMU's state".into())
            }
            _ => match self.rng.below(4) {
                0 => {
                    null_bytes = self.rng.chance(0.5);
                    (Vec::new(), "empty".into())
                }
                1 => (b"EVSIMFMU".to_vec(), "header only".into()),
                2 => {
                    let n = 1 + self.rng.below(300);
                    (
                        (0..n).map(|_| self.rng.next_u64() as u8).collect(),
                        format!("{n} random bytes"),
                    )
                }
                _ => {
                    // A header claiming a huge payload.
                    let mut b = b"EVSIMFMU".to_vec();
                    b.extend_from_slice(&1u32.to_le_bytes());
                    b.extend_from_slice(&(self.t.guid.len() as u16).to_le_bytes());
                    b.extend_from_slice(self.t.guid.as_bytes());
                    b.extend_from_slice(&u64::MAX.to_le_bytes());
                    (b, "payload length u64::MAX".into())
                }
            },
        };
        let into = if self.rng.chance(0.6) {
            0
        } else {
            self.pick_handle(k)
        };
        let null_ptr = self.rng.chance(0.04);
        let null_with_size = !null_bytes && !bytes.is_empty() && self.rng.chance(0.03);
        let inst = &self.insts[k];
        let want = if null_ptr || null_with_size || (inst.known() && inst.s.phase == P::Fatal) {
            Want::Error
        } else if !inst.known() {
            Want::Any
        } else if expect.is_none() {
            Want::Error
        } else if ambiguous {
            Want::OkOrError
        } else {
            Want::Ok
        };
        let c = inst.comp;
        let f = self.t.lib.api.deserialize_fmu_state;
        let mut handle = into as fmi2FMUstate;
        let p = if null_ptr {
            std::ptr::null_mut()
        } else {
            &mut handle as *mut _
        };
        let b = if null_bytes || null_with_size {
            std::ptr::null()
        } else {
            bytes.as_ptr() as *const fmi2Byte
        };
        let size = bytes.len();
        let got = self.call(12, "fmi2DeSerializeFMUstate", || unsafe {
            f(c, b, size, p)
        });
        self.check(
            k,
            &format!(
                "fmi2DeSerializeFMUstate({what}, {size} bytes{}, into {into:#x}{})",
                if null_bytes || null_with_size {
                    ", NULL bytes"
                } else {
                    ""
                },
                if null_ptr { ", NULL pointer" } else { "" }
            ),
            got,
            want,
        );
        if got == FATAL {
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if got != OK {
            if handle as usize != into {
                self.fail("a refused fmi2DeSerializeFMUstate changed *FMUstate".into());
            }
            return;
        }
        if ambiguous {
            self.note("a forged FMU state (checksum fixed) was accepted");
        }
        let h = handle as usize;
        let inst = &self.insts[k];
        let live_into = into != 0 && inst.state(into).is_some();
        if h == 0 || (live_into && h != into) {
            self.fail(format!(
                "fmi2DeSerializeFMUstate into {into:#x} returned handle {h:#x}"
            ));
        }
        if !live_into && inst.state(h).is_some() {
            self.fail(format!(
                "fmi2DeSerializeFMUstate returned {h:#x}, a handle already in use"
            ));
        }
        let generation = self.new_generation();
        let snap = expect.unwrap_or_else(|| Snap::unknown(self.t));
        let inst = &mut self.insts[k];
        if let Some(e) = inst.states.iter_mut().find(|s| s.handle == h) {
            e.snap = snap;
            e.generation = generation;
        } else {
            inst.states.push(StateEntry {
                handle: h,
                snap,
                generation,
            });
            self.dead_handles.retain(|&d| d != h);
        }
    }

    // ---- calls with NULL or foreign components ---------------------------------------------------
}
