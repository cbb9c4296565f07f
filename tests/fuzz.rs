//! The readers fuzzed: each starts from valid files of its format and reads them mutated (bits
//! flipped, bytes replaced, ranges cut and repeated, numbers swapped for extremes, the end cut
//! off), and must answer with a value or an error: never a panic and never a hang (a watchdog
//! aborts the run, naming the reader and the case, when one input takes over `HANG_SECS`).
//! What the clip, `.fap` and feature-point readers accept is written and read back unchanged.
//!
//! `scripts/test` runs a short pass (`DYNAFEX_FUZZ_CASES`, default 200 per reader, fixed seed);
//! `scripts/fuzz [SECONDS]` the long form (`DYNAFEX_FUZZ_SECS` per reader, a fresh seed, and
//! every failing input saved to `tests/data/regressions/`, which `regressions_stay_fixed` reads
//! on every run; `DYNAFEX_FUZZ_ONLY=fap,glb` picks readers).
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use dynafex::clip::{parse_clip, write_clip};
use dynafex::face::FeaturePointMap;
use dynafex::mpeg4::FapFile;
use dynafex::phonemes::{PhonemeFormat, export_phonemes, import_phonemes};

/// One input taking longer than this is a hang.
const HANG_SECS: u64 = 60;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// splitmix64: small, seedable, and the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
}

/// Numbers that break readers that trust them.
const EXTREMES: [&str; 12] = [
    "0",
    "-1",
    "1e30",
    "-1e30",
    "1e-30",
    "NaN",
    "inf",
    "4294967296",
    "18446744073709551616",
    "99999999999999999999999",
    "1e7",
    "-0",
];

/// One to four mutations of `seed`, kept under four times its size.
fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    let cap = seed.len() * 4 + 64;
    for _ in 0..1 + rng.below(4) {
        let n = b.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                b[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                b[i] = *[0u8, 0xff, b'"', b'[', b']', b'{', b'}', b'\n', b'-', b'9', b'=', b',']
                    .get(rng.below(12))
                    .unwrap();
            }
            2 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below(16.min(n - i));
                b.drain(i..i + len);
            }
            3 if n > 0 && n < cap => {
                let i = rng.below(n);
                let len = 1 + rng.below(64.min(n - i));
                let at = rng.below(n);
                let piece: Vec<u8> = b[i..i + len].to_vec();
                b.splice(at..at, piece);
            }
            4 => {
                // A run of digits becomes an extreme number.
                let digits: Vec<usize> = (0..n).filter(|&i| b[i].is_ascii_digit()).collect();
                if let Some(&start) = digits.get(rng.below(digits.len())) {
                    let end = (start..n).find(|&i| !b[i].is_ascii_digit() && b[i] != b'.').unwrap_or(n);
                    let with = EXTREMES[rng.below(EXTREMES.len())].as_bytes().to_vec();
                    b.splice(start..end, with);
                }
            }
            5 if n >= 4 => {
                // A little-endian u32 (a binary count or length) becomes an extreme.
                let i = rng.below(n / 4) * 4;
                let v: u32 = [0, 1, 0x7fff_ffff, 0xffff_ffff, 0x0100_0000][rng.below(5)];
                b[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
            6 if n > 0 => b.truncate(rng.below(n)),
            _ if n > 0 => {
                // A line repeated.
                let i = rng.below(n);
                let start = b[..i].iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
                let end = b[i..].iter().position(|&c| c == b'\n').map_or(n, |p| i + p + 1);
                if n + (end - start) < cap {
                    let line: Vec<u8> = b[start..end].to_vec();
                    b.splice(end..end, line);
                }
            }
            _ => b.push(b'0'),
        }
    }
    b
}

/// A reader under test: its name, its seed files, and what it does with one input (an `Err`
/// names a property that failed, such as a round trip; a panic is caught by the harness).
struct Reader {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    read: ReadFn,
}

/// What a reader does with one input.
type ReadFn = Box<dyn Fn(&[u8]) -> Result<(), String>>;

/// What the watchdog watches: the case running and since when.
type Busy = Mutex<Option<(String, Instant)>>;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Reads through a file (for readers that take a path), in a folder of the reader's own.
fn via_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn demo_phones() -> Vec<dynafex::phonemes::TimedPhone> {
    let doc = dynafex::ui::document::Document::open(&root().join("assets/demo/demo.toml")).unwrap();
    dynafex::clip::io::arpabet_phones(doc.clip().phonemes.alphabet, doc.phonemes())
}

/// A small glTF: a triangle pair with normals, a morph target, a material and a node tree.
fn small_glb() -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.1]];
    let offsets: [[f32; 3]; 4] = [[0.0, 0.0, 0.1], [0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]];
    let indices: [u16; 6] = [0, 1, 2, 1, 3, 2];
    let mut bin = Vec::new();
    for p in positions.iter().chain(&offsets) {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"name":"root","children":[1],"translation":[0,0.5,0]}},{{"name":"face","mesh":0,"scale":[1,1,1]}}],
"meshes":[{{"name":"face","primitives":[{{"attributes":{{"POSITION":0}},"indices":2,"material":0,"targets":[{{"POSITION":1}}]}}],
"extras":{{"targetNames":["jawOpen"]}}}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.6,0.5,1]}}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0.1]}},
{{"bufferView":1,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[0,0.1,0.1]}},
{{"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":48}},{{"buffer":0,"byteOffset":96,"byteLength":12}}],
"buffers":[{{"byteLength":{}}}]}}"#,
        bin.len()
    );
    dynafex::face::gltf::glb_container(json.as_bytes(), &bin)
}

fn small_wav() -> Vec<u8> {
    let mut cursor = std::io::Cursor::new(Vec::new());
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
    for i in 0..1600 {
        w.write_sample(((i as f32 * 0.05).sin() * 8000.0) as i16).unwrap();
    }
    w.finalize().unwrap();
    cursor.into_inner()
}

const SMALL_OBJ: &str = "# a cube with groups, materials, UVs and normals\nmtllib none.mtl\no head\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ng skin\nusemtl Skin\nf 1/1/1 2/2/1 3/3/1\nf 1 3 4\ng teeth\nusemtl Teeth\nf 5//1 6//1 7//1 8//1\nf -1 -2 -3\n";

fn readers(scratch: &Path) -> Vec<Reader> {
    let file = |p: &str| std::fs::read(root().join(p)).unwrap();
    let clip_seed = file("assets/demo/demo.toml");
    let fap_seed = file("tests/data/demo.fap");
    let map_seed = file("assets/faces/dynafex/dynafex_head.fp.json");
    let phones = demo_phones();
    let mut readers = vec![
        Reader {
            name: "clip",
            seeds: vec![clip_seed],
            read: Box::new(|b| {
                let Ok(parsed) = parse_clip(&text(b)) else { return Ok(()) };
                let again = parse_clip(&write_clip(&parsed.clip)).map_err(|e| format!("written back: {e:?}"))?;
                (again.clip == parsed.clip).then_some(()).ok_or_else(|| "the clip changed when written and read".into())
            }),
        },
        Reader {
            name: "fap",
            seeds: vec![fap_seed],
            read: Box::new(|b| {
                let Ok(mut f) = FapFile::parse(&text(b)) else { return Ok(()) };
                let again = FapFile::parse(&f.write()).map_err(|e| format!("written back: {e}"))?;
                // The writer writes integers (as the standard has them): decimals come back rounded.
                for r in &mut f.frames {
                    r.frame.values = r.frame.values.map(f32::round);
                }
                (again == f).then_some(()).ok_or_else(|| "the .fap changed when written and read".into())
            }),
        },
        Reader {
            name: "fp-map",
            seeds: vec![map_seed],
            read: Box::new(|b| {
                let Ok(m) = FeaturePointMap::parse(&text(b)) else { return Ok(()) };
                let again = FeaturePointMap::parse(&m.to_json()).map_err(|e| format!("written back: {e}"))?;
                (again.to_json() == m.to_json())
                    .then_some(())
                    .ok_or_else(|| "the map changed when written and read".into())
            }),
        },
        Reader {
            name: "obj",
            seeds: vec![SMALL_OBJ.as_bytes().to_vec()],
            read: Box::new(|b| {
                let _ = dynafex::face::parse_obj(&text(b));
                let _ = dynafex::face::obj::parse_mtl(&text(b));
                Ok(())
            }),
        },
    ];
    for (name, format) in PhonemeFormat::NAMES {
        let seed = export_phonemes(&phones, format, 24.0).unwrap().into_bytes();
        readers.push(Reader {
            name,
            seeds: vec![seed],
            read: Box::new(move |b| {
                let _ = import_phonemes(&text(b), format, 24.0, None);
                Ok(())
            }),
        });
    }
    let gltf_dir = scratch.join("gltf");
    std::fs::create_dir_all(&gltf_dir).unwrap();
    readers.push(Reader {
        name: "glb",
        seeds: vec![small_glb()],
        read: Box::new(move |b| {
            let _ = dynafex::face::read_gltf_scene(&via_file(&gltf_dir, "case.glb", b));
            Ok(())
        }),
    });
    let audio_dir = scratch.join("audio");
    std::fs::create_dir_all(&audio_dir).unwrap();
    let mut audio_seeds = vec![("wav", small_wav())];
    for ext in ["flac", "mp3", "ogg", "opus"] {
        audio_seeds.push((ext, file(&format!("tests/data/audio/tone.{ext}"))));
    }
    for (ext, seed) in audio_seeds {
        let dir = audio_dir.clone();
        readers.push(Reader {
            name: match ext {
                "wav" => "audio-wav",
                "flac" => "audio-flac",
                "mp3" => "audio-mp3",
                "ogg" => "audio-ogg",
                _ => "audio-opus",
            },
            seeds: vec![seed],
            read: Box::new(move |b| {
                let _ = dynafex::audio::read_audio(&via_file(&dir, &format!("case.{ext}"), b));
                Ok(())
            }),
        });
    }
    readers
}

/// How a failing case is told and kept.
fn failure(reader: &str, seed: u64, case: u64, what: &str, input: &[u8]) -> String {
    if std::env::var_os("DYNAFEX_FUZZ_SAVE").is_some() {
        let dir = root().join("tests/data/regressions");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("{reader}-{seed:x}-{case}.bin")), input).unwrap();
    }
    format!("{reader}: case {case} of seed {seed:#x} {what}")
}

/// Runs `reader` on one input under the watchdog; `None` when it held.
fn run_one(reader: &Reader, input: &[u8], busy: &Busy, label: String) -> Option<String> {
    *busy.lock().unwrap() = Some((label, Instant::now()));
    let result = catch_unwind(AssertUnwindSafe(|| (reader.read)(input)));
    *busy.lock().unwrap() = None;
    match result {
        Ok(Ok(())) => None,
        Ok(Err(e)) => Some(e),
        Err(p) => Some(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
    }
}

/// Aborts the process if one input runs past `HANG_SECS`: a hang fails the run, naming the case.
fn watchdog() -> Arc<Busy> {
    let busy: Arc<Busy> = Arc::new(Mutex::new(None));
    let watched = busy.clone();
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(500));
            if let Some((label, since)) = watched.lock().unwrap().as_ref()
                && since.elapsed() > Duration::from_secs(HANG_SECS)
            {
                eprintln!("fuzz: {label} has run for over {HANG_SECS} s: a hang");
                std::process::abort();
            }
        }
    });
    busy
}

#[test]
fn every_reader_answers_every_mutated_input_with_a_value_or_an_error() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let env_u64 = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let cases = env_u64("DYNAFEX_FUZZ_CASES").unwrap_or(200);
    let secs = env_u64("DYNAFEX_FUZZ_SECS");
    let seed = env_u64("DYNAFEX_FUZZ_SEED").unwrap_or(0x00d1_7afe);
    let busy = watchdog();
    let quiet = std::panic::take_hook();
    // Caught panics are findings, reported below; the default hook would print each one.
    std::panic::set_hook(Box::new(|_| {}));
    let total = AtomicU64::new(0);
    let mut findings = Vec::new();
    let mut report = Vec::new();
    // DYNAFEX_FUZZ_ONLY=fap,glb fuzzes those readers alone.
    let only: Option<Vec<String>> =
        std::env::var("DYNAFEX_FUZZ_ONLY").ok().map(|v| v.split(',').map(str::to_string).collect());
    for reader in readers(&scratch) {
        if only.as_ref().is_some_and(|o| !o.iter().any(|n| n == reader.name)) {
            continue;
        }
        let started = Instant::now();
        let mut rng = Rng(seed ^ reader.name.bytes().fold(0u64, |h, c| h.wrapping_mul(31).wrapping_add(u64::from(c))));
        let (mut n, mut found) = (0u64, 0);
        // The seeds themselves first: a valid file must read.
        for s in &reader.seeds {
            if let Some(e) = run_one(&reader, s, &busy, format!("{} seed", reader.name)) {
                findings.push(failure(reader.name, seed, 0, &format!("on its unmutated seed: {e}"), s));
            }
        }
        loop {
            let done = match secs {
                Some(s) => started.elapsed() >= Duration::from_secs(s),
                None => n >= cases,
            };
            // A reader that keeps failing has said enough; the others still get their turn.
            if done || found >= 5 {
                break;
            }
            let base = &reader.seeds[rng.below(reader.seeds.len())];
            let input = mutate(base, &mut rng);
            if let Some(e) = run_one(&reader, &input, &busy, format!("{} case {n} of seed {seed:#x}", reader.name)) {
                findings.push(failure(reader.name, seed, n, &e, &input));
                found += 1;
            }
            n += 1;
        }
        total.fetch_add(n, Ordering::Relaxed);
        report.push(format!("{}: {n} cases in {:.1} s", reader.name, started.elapsed().as_secs_f64()));
    }
    std::panic::set_hook(quiet);
    eprintln!("fuzz (seed {seed:#x}):\n  {}", report.join("\n  "));
    eprintln!("fuzz: {} cases, {} findings", total.load(Ordering::Relaxed), findings.len());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
}

/// Every input that once failed reads to a value or an error now (the reader is the file's
/// name up to its first dash; an unknown reader fails, so that no file is read by nothing).
#[test]
fn regressions_stay_fixed() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-regressions");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let readers = readers(&scratch);
    let dir = root().join("tests/data/regressions");
    let busy = watchdog();
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "bin") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let reader = readers
            .iter()
            .filter(|r| name.starts_with(&format!("{}-", r.name)))
            .max_by_key(|r| r.name.len())
            .unwrap_or_else(|| panic!("{name}: no reader of that name"));
        let input = std::fs::read(&path).unwrap();
        assert_eq!(run_one(reader, &input, &busy, name.clone()), None, "{name}");
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} regression inputs in {}", dir.display());
}
