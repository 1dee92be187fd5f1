//! A parallel sum whose order does not depend on the threads.
//!
//! rayon splits a reduction by the work it sees stolen, so the order of a floating-point sum,
//! and its last bits, change with the thread count and with whether the caller is one of the
//! pool's threads. Summed in fixed chunks, in order, and the chunks' sums in order, a run gives
//! the same bits at any thread count (tests/cli.rs compares the frames at 1 and 2 threads).
use rayon::prelude::*;

/// Items per chunk: enough for a parallel task, few chunks for the serial sum.
const CHUNK: usize = 4096;

/// The sum of `f` over `items`, added in the same order at any thread count.
pub fn ordered_sum<T: Sync>(items: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    items
        .par_chunks(CHUNK)
        .map(|chunk| chunk.iter().map(&f).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adds_the_chunks_in_order() {
        // 1, then 2^-53s: added to 1 one by one each rounds away, summed within a chunk they
        // add up, so the sum shows the order
        let mut items = vec![2f64.powi(-53); 3 * CHUNK];
        items[0] = 1.0;
        let serial = items
            .chunks(CHUNK)
            .fold(0.0, |total, chunk| total + chunk.iter().sum::<f64>());
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let sum = pool.install(|| ordered_sum(&items, |&x| x));
            assert_eq!(sum.to_bits(), serial.to_bits(), "{threads} threads");
        }
    }
}
