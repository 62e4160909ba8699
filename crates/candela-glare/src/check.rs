//! The check picture: the tone-mapped picture in grey with each glare source in its own
//! colour, as evalglare's `-c` check file shows them, so a user can see at once what was
//! counted as a source.

/// Colours given to sources in turn (display RGB).
const PALETTE: [[f32; 3]; 6] = [
    [1.0, 0.15, 0.1],
    [0.1, 0.85, 0.2],
    [0.2, 0.4, 1.0],
    [1.0, 0.8, 0.0],
    [0.9, 0.2, 0.9],
    [0.0, 0.85, 0.9],
];

/// Colour of source `index` in the check picture.
pub fn source_colour(index: u32) -> [f32; 3] {
    PALETTE[index as usize % PALETTE.len()]
}

/// Turn a display-referred RGB picture (values 0–1, row-major) into the check picture:
/// grey everywhere, sources tinted by their colour at their displayed brightness (never
/// darker than a quarter, so that dim tones still show their colour), the task area in
/// blue, pixels outside the view black.
pub fn check_picture(display: &mut [f32], labels: &[u32], task: &[bool], valid: &[bool]) {
    for (k, p) in display.chunks_exact_mut(3).enumerate() {
        if !valid[k] {
            p.copy_from_slice(&[0.0; 3]);
            continue;
        }
        let grey = (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]).clamp(0.0, 1.0);
        let out = if labels[k] != u32::MAX {
            let c = source_colour(labels[k]);
            let v = grey.max(0.25);
            [c[0] * v, c[1] * v, c[2] * v]
        } else if task[k] {
            [grey * 0.4, grey * 0.6, grey.max(0.2)]
        } else {
            [grey; 3]
        };
        p.copy_from_slice(&out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_coloured_and_the_rest_grey() {
        let mut d = vec![0.5f32; 9];
        check_picture(
            &mut d,
            &[0, u32::MAX, u32::MAX],
            &[false, true, false],
            &[true, true, false],
        );
        assert!(d[0] > d[1] && d[0] > d[2]);
        assert!(d[5] > d[3]);
        assert_eq!(&d[6..9], &[0.0, 0.0, 0.0]);
    }
}
