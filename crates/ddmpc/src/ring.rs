//! Where index `k` lives in a ring of `n` slots, `k mod n`, found without a division for the
//! indices the ring holds: a step reads the reference and the stage models through such rings
//! about a hundred times at N = 20, and a 64-bit division takes tens of cycles. Below every
//! layer, as the kernels.

/// The first index a ring holds, with its slot `first mod n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct RingStart {
    first: usize,
    slot: usize,
}

impl RingStart {
    /// A ring of `n ≥ 1` slots that starts at index `k`.
    pub(crate) fn at(k: usize, n: usize) -> Self {
        Self {
            first: k,
            slot: k % n,
        }
    }

    pub(crate) fn first(self) -> usize {
        self.first
    }

    /// The ring of `n` slots dropped its first index.
    pub(crate) fn advance(&mut self, n: usize) {
        self.first += 1;
        self.slot += 1;
        if self.slot == n {
            self.slot = 0;
        }
    }

    /// `k mod n`: one addition for `first ≤ k < first + n`, a division for any other `k`.
    #[inline]
    pub(crate) fn slot(self, k: usize, n: usize) -> usize {
        match k.checked_sub(self.first) {
            // below 2n, which a length fits
            Some(d) if d < n => {
                let s = self.slot + d;
                if s < n {
                    s
                } else {
                    s - n
                }
            }
            _ => k % n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RingStart;

    #[test]
    fn a_slot_is_the_index_mod_n_everywhere() {
        for n in [1usize, 2, 3, 7, 8, 23] {
            for first in [0usize, 1, 5, 22, 23, 1000, usize::MAX - 200] {
                let mut r = RingStart::at(first, n);
                for step in 0..3 * n {
                    let f = r.first();
                    assert_eq!(f, first + step);
                    // held, before, after and far from the window
                    let ks = [
                        f.saturating_sub(2 * n + 3),
                        f.saturating_sub(1),
                        f,
                        f.saturating_add(n - 1),
                    ]
                    .into_iter()
                    .chain([
                        f.saturating_add(n),
                        f.saturating_add(5 * n),
                        usize::MAX,
                    ]);
                    for k in ks {
                        assert_eq!(r.slot(k, n), k % n, "n = {n}, first = {f}, k = {k}");
                    }
                    r.advance(n);
                }
            }
        }
    }
}
