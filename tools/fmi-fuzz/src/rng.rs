//! A deterministic PRNG (splitmix64): one seed and one sequence number give the same calls
//! on every machine, which is what makes a failure replayable.

pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
}

/// The seed of sequence `seq` of FMU number `fmu` in a run with `seed`.
pub fn sequence_seed(seed: u64, fmu: usize, seq: u64) -> u64 {
    let mut r = Rng::new(seed ^ ((fmu as u64) << 56) ^ seq.wrapping_mul(0x2545_f491_4f6c_dd1d));
    r.next_u64()
}
