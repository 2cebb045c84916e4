//! Vector kernels shared by the layers above (the exact model's quadrature, the active set's
//! triangular solves and Gram–Schmidt): below every layer, so none depends on another for them.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

/// `aᵀ b` over the shorter of the two, with four accumulators: one running sum would make
/// every product wait for the previous addition.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum::<f64>();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    // lanes 0, 1 and 2, 3 are two vector registers: summed in this order they stay so
    // (pairing lanes 0 and 1 first makes the loop shuffle its operands)
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::dot;

    #[test]
    fn dot_sums_every_product_of_the_shorter_length() {
        for len in 0..11 {
            let a: Vec<f64> = (0..len).map(|i| 1.0 + i as f64).collect();
            let b: Vec<f64> = (0..len + 2).map(|i| 0.5 * i as f64 - 1.0).collect();
            let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            // small integers and halves: every partial sum is exact
            assert_eq!(dot(&a, &b), want, "len {len}");
            assert_eq!(dot(&b, &a), want, "len {len}, swapped");
        }
    }
}
