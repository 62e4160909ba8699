//! Work bounds of the MGF parser against hostile transforms: nested `xf -a` arrays may not
//! multiply to more than `MAX_REPEAT` instances, and large `-i`/`-a` counts give the right
//! transforms (they cost O(log n) matrix products since profiling the `parse_mgf` fuzz
//! target; `xf.rs` tests the powers).

use candela_scene::mgf::error::ErrorKind;
use candela_scene::mgf::xf::MAX_REPEAT;
use candela_scene::mgf::{Parser, Stats};

const TRIANGLE: &str = "v a =\np 0 0 0\nv b =\np 1 0 0\nv c =\np 0 1 0\n";

fn run(text: &str) -> (Result<(), ErrorKind>, Parser<Stats>) {
    let mut p = Parser::new(Stats::new(true));
    p.nqcdivs = 2;
    let r = p.load_str("limits.mgf", text).map_err(|e| e.kind);
    (r, p)
}

#[test]
fn nested_arrays_are_bounded_by_their_product() {
    // 100^4 = 10^8 passes: over a minute before the bound; now refused at the fourth level
    let text = format!(
        "{TRIANGLE}{}f a b c\n{}",
        "xf -a 100\n".repeat(4),
        "xf\n".repeat(4)
    );
    let (r, p) = run(&text);
    assert_eq!(r, Err(ErrorKind::IllegalValue));
    assert_eq!(p.handler.faces, 0);
    // the same limit as one xf's own product
    let text = format!("{TRIANGLE}xf -a 1000 -a 1001\nf a b c\nxf\n");
    assert_eq!(run(&text).0, Err(ErrorKind::IllegalValue));
    // nesting up to the limit still works: 10 x 10 x 10 instances of one face
    let text = format!(
        "{TRIANGLE}{}f a b c\n{}",
        "xf -a 10 -t 1 0 0\n".repeat(3),
        "xf\n".repeat(3)
    );
    let (r, p) = run(&text);
    assert_eq!(r, Ok(()));
    assert_eq!(p.handler.faces, 1000);
    // sequential arrays are not nested: each is bounded on its own
    let text = format!("{TRIANGLE}{}", "xf -a 1000\nf a b c\nxf\n".repeat(3));
    let (r, p) = run(&text);
    assert_eq!(r, Ok(()));
    assert_eq!(p.handler.faces, 3000);
    assert_eq!(MAX_REPEAT, 1_000_000);
}

#[test]
fn nested_arrays_through_includes_are_bounded() {
    let dir = std::env::temp_dir().join(format!("candela_mgf_limits_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let inner = dir.join("inner.mgf");
    std::fs::write(&inner, "xf -a 1001\nf a b c\nxf\n").unwrap();
    let top = dir.join("top.mgf");
    std::fs::write(&top, format!("{TRIANGLE}xf -a 1000\ni inner.mgf\nxf\n")).unwrap();
    let mut p = Parser::new(Stats::new(true));
    let e = p.load(&top).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Include);
    assert_eq!(
        e.inner.as_ref().map(|i| i.kind),
        Some(ErrorKind::IllegalValue)
    );
    // an include's own array counts too
    std::fs::write(
        &top,
        format!("{TRIANGLE}xf -a 1000\ni inner.mgf -a 1001\nxf\n"),
    )
    .unwrap();
    let mut p = Parser::new(Stats::new(true));
    assert_eq!(p.load(&top).unwrap_err().kind, ErrorKind::IllegalValue);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn repeat_counts_cost_log_n() {
    // 1000 instances of -i 10^5 were 10^8 products (0.6 s optimised); a line of 300
    // `-i 1000000` segments 3*10^8
    let text = format!("{TRIANGLE}xf -a 1000 -i 100000 -t 1 0 0\nf a b c\nxf\n");
    let (r, p) = run(&text);
    assert_eq!(r, Ok(()));
    assert_eq!(p.handler.faces, 1000);
    let (lo, hi) = p.handler.bbox.unwrap();
    // -i applies to the translation after it: every instance 10^5 along x
    assert_eq!((lo[0], hi[0]), (100_000.0, 100_001.0));
    let text = format!(
        "{TRIANGLE}xf {}-rz 1\nf a b c\nxf\n",
        "-i 1000000 ".repeat(300)
    );
    let (r, p) = run(&text);
    assert_eq!(r, Ok(()));
    assert_eq!(p.handler.faces, 1);
    // the last instances of a long array (the nth instance took n products)
    let text = format!("{TRIANGLE}xf -a 20000 -rz 0.001\nxf\n");
    let (r, _) = run(&text);
    assert_eq!(r, Ok(()));
}
