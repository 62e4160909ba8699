//! Byte-run scanning shared by the run-length coders (Radiance's per-component RLE and
//! the SGILOG planes of LogLuv TIFF): both look for runs of equal bytes in one component
//! plane, and both spend most of their time either inside long runs or in noisy data with
//! no runs at all, so both tests go eight bytes at a time.

/// How many bytes at the start of `bytes` (not empty) equal the first.
#[inline]
pub(crate) fn run_length(bytes: &[u8]) -> usize {
    let first = bytes[0];
    let pattern = u64::from_le_bytes([first; 8]);
    let mut cnt = 1;
    while cnt + 8 <= bytes.len() {
        let word = u64::from_le_bytes(bytes[cnt..cnt + 8].try_into().expect("8 bytes"));
        let differ = word ^ pattern;
        if differ != 0 {
            return cnt + (differ.trailing_zeros() / 8) as usize;
        }
        cnt += 8;
    }
    cnt + bytes[cnt..].iter().take_while(|&&b| b == first).count()
}

/// The first position at or after `pos`, in steps of eight, whose next eight bytes may
/// hold the start of a run: positions skipped are ones where no byte equals its
/// successor, so each of them would be a run of one.
#[inline]
pub(crate) fn skip_singletons(bytes: &[u8], mut pos: usize) -> usize {
    while pos + 9 <= bytes.len() {
        let a = u64::from_le_bytes(bytes[pos..pos + 8].try_into().expect("8 bytes"));
        let b = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let x = a ^ b;
        let has_zero_byte = x.wrapping_sub(0x0101_0101_0101_0101) & !x & 0x8080_8080_8080_8080;
        if has_zero_byte != 0 {
            break;
        }
        pos += 8;
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_counted_across_word_boundaries() {
        assert_eq!(run_length(&[3]), 1);
        assert_eq!(run_length(&[3; 127]), 127);
        for k in 1..40 {
            let mut v = vec![9u8; k];
            v.extend_from_slice(&[8, 9, 9]);
            assert_eq!(run_length(&v), k, "{k}");
        }
    }

    #[test]
    fn skipping_never_passes_a_run() {
        let noisy: Vec<u8> = (0..64u8).collect();
        assert_eq!(skip_singletons(&noisy, 0), 56);
        for at in 0..60 {
            let mut v = noisy.clone();
            v[at + 1] = v[at];
            let p = skip_singletons(&v, 0);
            assert!(p <= at && at < p + 8, "pair at {at}, stopped at {p}");
        }
    }
}
