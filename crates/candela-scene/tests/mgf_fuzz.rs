//! Mutation fuzz of the MGF parser: deterministic byte mutations of a valid corpus must give
//! a result or a typed error, never a panic, through the statistics, the writer and the
//! Radiance translator handlers; what `to-rad` writes must read back through `from-rad`,
//! and mutated Radiance and OBJ text must give a result or a typed error too.

use candela_scene::mgf::obj::ObjToMgf;
use candela_scene::mgf::{
    parse_keep, rad_to_mgf, Parser, RadUnit, Stats, ToRad, ToRadOptions, Writer,
};
use std::path::Path;

const CORPUS: &[&str] = &[
    "#?MGF 1.1\nv c =\n\tp 0 0 0\n\tn 0 0 1\nv t =\n\tp 0 0 2\nm lamp =\n\tc\n\t\tcct 3000\n\ted 100\nsph c 1\n",
    "c red =\n\tcxy .6 .3\nc blue =\n\tcspec 400 700 1 2 3 4 5\nc mix =\n\tcmix 1 red 2 blue\nm x =\n\tsides 1\n\tir 1.5 0\n\trd .2\n\ttd .1\n\trs .1 .05\n\tts .1 0\n",
    "v a =\np 0 0 0\nv b =\np 1 0 0\nv d =\np 1 1 0\nv e =\np 0 1 0\nf a b d e\nprism a b d e .5\nfh a b d e - a b d\n",
    "v c =\np 0 0 0\nn 1 1 1\nv t =\np 0 0 3\nxf -t 1 2 3 -rx 30 -ry 20 -rz 10 -s 2 -mx\ncyl c .5 t\ncone c 1 t 0\nring c 0 1\ntorus c 1 2\nxf\n",
    "v v0 =\np 0 0 0\nxf -a 3 -t 1 0 0 -a 2 -t 0 1 0 -i 1 -t 15 30 45\nsph v0 0.1\nxf\no body\no arm\nsph v0 \\\n 2\no\no\nies lamp.ies -m 2 -rz 90 -t .1 0 0\n",
];

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&[u8]] = &[
    b"-a 9 ",
    b"xf\n",
    b"o\n",
    b"v ",
    b" = ",
    b"-",
    b"1e308",
    b"nan",
    b"\\\n",
    b"#",
    b"0",
    b"-1",
    b"sph ",
    b"i nope.mgf\n",
    b"cmix 1 ",
    b"\n",
    b" ",
    b"\x00",
    b"\xff",
];

fn mutate(rng: &mut Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(b.len() + 1);
        match rng.below(5) {
            0 if at < b.len() => b[at] ^= 1 << rng.below(8),
            1 if at < b.len() => {
                let n = rng.below(8).min(b.len() - at);
                b.drain(at..at + n);
            }
            2 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                b.splice(at..at, t.iter().copied());
            }
            3 => b.truncate(at),
            _ => {
                if at < b.len() {
                    b[at] = b"0123456789.-+e"[rng.below(14)];
                }
            }
        }
    }
    b
}

#[test]
fn mutations_never_panic() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let keeps = ["f,v,p", "f,v,p,n,xf", "1", "2", "c,cxy,m,rd,f,v,p,o"];
    let mut ok = 0;
    let mut errors = 0;
    for round in 0..4000 {
        let base = CORPUS[round % CORPUS.len()].as_bytes();
        let text = mutate(&mut rng, base);
        let text = String::from_utf8_lossy(&text).into_owned();
        let mut p = Parser::new(Stats::default());
        p.nqcdivs = 2;
        match p.load_str("fuzz.mgf", &text) {
            Ok(()) => ok += 1,
            Err(e) => {
                errors += 1;
                assert!(!e.to_string().is_empty());
            }
        }
        let keep = parse_keep(keeps[round % keeps.len()]).unwrap();
        let mut w = Parser::new(Writer::new(Vec::new(), keep));
        w.nqcdivs = 2;
        if w.load_str("fuzz.mgf", &text).is_ok() {
            // what we write must parse again without a panic
            let out = w.handler.finish().unwrap();
            let mut again = Parser::new(Stats::default());
            again.nqcdivs = 2;
            let _ = again.load_str("out.mgf", &String::from_utf8_lossy(&out));
        }
        let mut r = Parser::new(ToRad::new(ToRadOptions::default()));
        r.nqcdivs = 2;
        if r.load_str("fuzz.mgf", &text).is_ok() {
            // our Radiance output is good Radiance: from-rad reads it; its MGF parses or
            // gives a typed error (reducing a sphere at 1e308 loses its cone ends to
            // rounding, a legal entity the reduction cannot take)
            let rad = r.handler.geometry;
            let mgf = rad_to_mgf("out.rad", &rad, RadUnit::Metre)
                .unwrap_or_else(|e| panic!("{e}\n{rad}"));
            let mut again = Parser::new(Stats::default());
            again.nqcdivs = 2;
            let _ = again.load_str("back.mgf", &mgf);
        }
    }
    assert!(ok > 100 && errors > 100, "ok {ok} errors {errors}");
}

const RAD_CORPUS: &[&str] = &[
    "void plastic red\n0\n0\n5 .6 .2 .1 .04 .05\nred polygon f.1\n0\n0\n9 0 0 0 1 0 0 1 1 0\n",
    "void glass g\n0\n0\n4 .9 .9 .9 1.5\ng sphere s\n0\n0\n4 0 0 0 1\nvoid alias h g\nh cup c\n0\n0\n8 0 0 0 0 0 1 .2 .1\n",
    "# c\nvoid trans2 t\n4 0 0 1 .\n0\n8 .7 .6 .6 .03 .05 .1 .4 .3\nt ring r\n0\n0\n8 0 0 0 0 0 1 0 1\nvoid illum i\n1 t\n0\n3 1 1 1\n",
];

const OBJ_CORPUS: &[&str] = &[
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\nvt 0 0\no a\ng b\nusemtl m\nf 1/1/1 2/1/1 3/1/1\nf -3 -2 -1\n",
    "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 1//1 2 3\n",
];

#[test]
fn radiance_and_obj_mutations_never_panic() {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let (mut ok, mut errors) = (0, 0);
    for round in 0..3000 {
        let rad = mutate(&mut rng, RAD_CORPUS[round % RAD_CORPUS.len()].as_bytes());
        match rad_to_mgf("fuzz.rad", &String::from_utf8_lossy(&rad), RadUnit::Metre) {
            Ok(mgf) => {
                ok += 1;
                let mut p = Parser::new(Stats::default());
                p.nqcdivs = 2;
                let _ = p.load_str("out.mgf", &mgf);
            }
            Err(e) => {
                errors += 1;
                assert!(e.line > 0 && !e.message.is_empty());
            }
        }
        let obj = mutate(&mut rng, OBJ_CORPUS[round % OBJ_CORPUS.len()].as_bytes());
        let mut t = ObjToMgf::new(Path::new("/nonexistent"));
        if t.add("fuzz.obj", &String::from_utf8_lossy(&obj), &|_| {
            Err(std::io::ErrorKind::NotFound.into())
        })
        .is_ok()
        {
            let mgf = t.finish();
            let mut p = Parser::new(Stats::default());
            p.load_str("out.mgf", &mgf)
                .unwrap_or_else(|e| panic!("{e}\n{mgf}"));
        }
    }
    assert!(ok > 100 && errors > 100, "ok {ok} errors {errors}");
}

#[test]
fn corpus_is_valid() {
    for (i, text) in CORPUS.iter().enumerate() {
        let mut p = Parser::new(Stats::default());
        // the last entry names an ies file that is not there: ies arguments are only checked
        p.load_str("c.mgf", text)
            .unwrap_or_else(|e| panic!("corpus {i}: {e}"));
        assert!(p.handler.faces > 0 || i == 1, "corpus {i}");
    }
}
