//! Round trips of the two text formats: clip scripts and `.fap` files. Property tests generate
//! documents, write them, read them back and write them again; arbitrary text never panics the
//! parsers.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod common;

use common::{clip, fap_file};
use dynafex::clip::{load_clip, parse_clip, write_clip};
use dynafex::mpeg4::FapFile;
use proptest::prelude::*;
use std::path::Path;

fn demo_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml")
}

#[test]
fn the_demo_clip_saves_back_to_the_identical_file() {
    let text = std::fs::read_to_string(demo_path()).unwrap();
    let loaded = load_clip(&demo_path()).unwrap();
    assert_eq!(write_clip(&loaded.clip), text);
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    assert!(loaded.phonemes.len() > 50);
}

proptest! {
    #[test]
    fn clips_write_read_and_write_identically(c in clip()) {
        let text = write_clip(&c);
        let parsed = parse_clip(&text).map_err(|e| TestCaseError::fail(format!("{e:?}\n{text}")))?;
        prop_assert_eq!(&parsed.clip, &c);
        prop_assert_eq!(write_clip(&parsed.clip), text);
    }

    #[test]
    fn fap_files_write_read_and_write_identically(f in fap_file()) {
        let text = f.write();
        let back = FapFile::parse(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back, &f);
        prop_assert_eq!(back.write(), text);
    }

    #[test]
    fn fap_files_with_crlf_and_comments_read_the_same(f in fap_file()) {
        let text = f.write();
        let noisy: String = text.lines().map(|l| format!("{l}\r\n# note\r\n")).collect();
        prop_assert_eq!(FapFile::parse(&noisy).map_err(|e| TestCaseError::fail(e.to_string()))?, f);
    }

    #[test]
    fn the_parsers_never_panic_on_arbitrary_text(s in "\\PC{0,400}") {
        let _ = parse_clip(&s);
        let _ = FapFile::parse(&s);
        let _ = dynafex::clip::io::parse_phoneme_tsv(&s, Default::default());
    }

    #[test]
    fn truncating_a_fap_file_is_an_error_not_a_panic(f in fap_file(), cut in 0usize..2000) {
        let text = f.write();
        let cut = cut.min(text.len());
        if cut < text.len() && !f.frames.is_empty() {
            let partial = &text[..cut];
            if let Ok(back) = FapFile::parse(partial) {
                // A cut at a line end inside the last value line may still parse; it must then
                // be a true prefix of the frames.
                prop_assert!(back.frames.len() <= f.frames.len());
            }
        }
    }
}
