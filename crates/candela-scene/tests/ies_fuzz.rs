//! Deterministic mutation fuzz of the IES reader: thousands of mutated copies of a small
//! corpus must each parse or return an error, never panic; successful parses must give a
//! finite flux.

use candela_scene::ies::{dist::Distribution, IesFile};

const CORPUS: &[&str] = &[
    "IESNA:LM-63-2002\n[TEST] a\nTILT=NONE\n1 1000 1 5 3 1 2 0.5 0.5 0.2\n1.0 1.0 100\n0 22.5 45 67.5 90\n0 45 90\n1000 900 700 400 100\n1000 800 600 300 50\n900 800 600 300 0\n",
    "IESNA91\nTILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.8\n2 500 1.5 3 1 1 1 -0.3 -0.3 0\n0.95 1 40\n0 90 180\n0\n100 50 10\n",
    "IES:LM-63-2019\n[MANUFAC] x\n[MORE] y\nTILT=NONE\n1 -1 1 3 2 2 2 0 0 0\n1 1.00001 10\n-90 0 90\n0 90\n5 5 5\n5 5 5\n",
    "A 1986 file\nTILT=NONE\n1 1000 1 3 5 1 1 0 0 0\n1 1 10\n90 135 180\n0 90 180 270 360\n1 2 3\n1 2 3\n1 2 3\n1 2 3\n1 2 3\n",
];

/// xorshift64*: a fixed sequence, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const PIECES: &[&[u8]] = &[
    b"-",
    b"1e308",
    b"NaN",
    b"inf",
    b"\n",
    b" ",
    b"0",
    b"99999999",
    b"TILT=",
    b"[",
    b"]",
    b",",
    b"-90",
    b"360",
    b".",
];

fn mutate(rng: &mut Rng, src: &[u8]) -> Vec<u8> {
    let mut v = src.to_vec();
    for _ in 0..1 + rng.below(4) {
        if v.is_empty() {
            break;
        }
        let at = rng.below(v.len());
        match rng.below(5) {
            0 => v[at] = (rng.next() & 0xff) as u8,
            1 => {
                v.remove(at);
            }
            2 => {
                let p = PIECES[rng.below(PIECES.len())];
                v.splice(at..at, p.iter().copied());
            }
            3 => v.truncate(at),
            _ => {
                let end = (at + 1 + rng.below(8)).min(v.len());
                let chunk = v[at..end].to_vec();
                v.splice(at..at, chunk);
            }
        }
    }
    v
}

#[test]
fn mutated_ies_never_panics() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut err) = (0, 0);
    for round in 0..4000 {
        let src = CORPUS[round % CORPUS.len()].as_bytes();
        let m = mutate(&mut rng, src);
        let text = String::from_utf8_lossy(&m);
        match IesFile::parse(&text, "fuzz.ies") {
            Ok(f) => {
                let d = Distribution::new(&f);
                let l = d.total_lumens();
                assert!(
                    l.is_finite() || f.candela_scale().abs() > 1e300,
                    "round {round}: flux {l}"
                );
                if round % 20 == 0 {
                    let _ = d.spread(0.0);
                }
                let _ = d.candela_dir([0.3, -0.4, -0.866]);
                ok += 1;
            }
            Err(e) => {
                assert!(e.to_string().starts_with("fuzz.ies:"), "{e}");
                err += 1;
            }
        }
    }
    assert!(ok > 100 && err > 100, "ok {ok} err {err}");
}

fn ldt_corpus() -> String {
    let mut s = String::new();
    for l in [
        "Acme", "1", "4", "8", "45", "5", "45", "rep", "lum", "no", "f.ldt", "2026", "600", "0",
        "80", "500", "0", "0", "0", "0", "0", "100", "85", "1", "0", "1", "2", "LED", "2000",
        "3000K", "80", "25",
    ] {
        s.push_str(l);
        s.push('\n');
    }
    for _ in 0..10 {
        s.push_str("0.5\n");
    }
    for k in 0..8 {
        s.push_str(&format!("{}\n", 45 * k));
    }
    for k in 0..5 {
        s.push_str(&format!("{}\n", 45 * k));
    }
    for k in 0..15 {
        s.push_str(&format!("{}\n", 100 + 7 * k));
    }
    s
}

#[test]
fn mutated_eulumdat_never_panics() {
    let src = ldt_corpus();
    assert!(IesFile::parse_eulumdat(&src, "fuzz.ldt").is_ok());
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let (mut ok, mut err) = (0, 0);
    for round in 0..3000 {
        let m = mutate(&mut rng, src.as_bytes());
        match IesFile::parse_eulumdat(&String::from_utf8_lossy(&m), "fuzz.ldt") {
            Ok(f) => {
                let d = Distribution::new(&f);
                let _ = d.total_lumens();
                if round % 20 == 0 {
                    let _ = d.spread(90.0);
                }
                ok += 1;
            }
            Err(e) => {
                assert!(e.to_string().starts_with("fuzz.ldt:"), "{e}");
                err += 1;
            }
        }
    }
    assert!(ok > 50 && err > 50, "ok {ok} err {err}");
}
