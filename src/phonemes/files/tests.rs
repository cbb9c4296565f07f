use super::*;

fn phones(list: &[(f64, f64, &str)]) -> Vec<TimedPhone> {
    list.iter().map(|(a, b, p)| TimedPhone::new(*a, *b, *p)).collect()
}

#[test]
fn every_format_written_reads_back() {
    let track = phones(&[
        (0.0, 0.25, "SIL"),
        (0.25, 0.32, "HH"),
        (0.32, 0.45, "AH"),
        (0.45, 0.5, "L"),
        (0.5, 0.7, "OW"),
        (0.8, 0.9, "M"),
        (0.9, 1.2, "SIL"),
    ]);
    for (name, format) in PhonemeFormat::NAMES {
        let text = export_phonemes(&track, format, 100.0).unwrap();
        let back = import_phonemes(&text, format, 100.0, None).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        match format {
            PhonemeFormat::Tsv | PhonemeFormat::Json | PhonemeFormat::Lab => assert_eq!(back, track, "{name}"),
            PhonemeFormat::TextGrid => {
                // The gap at 0.7-0.8 comes back as a silent interval.
                let mut want = track.clone();
                want.insert(5, TimedPhone::new(0.7, 0.8, "SIL"));
                assert_eq!(back, want, "{name}");
            }
            _ => {
                // Mouth-shape formats: each phone's shape holds over its time.
                let shape = |p: &TimedPhone| match format {
                    PhonemeFormat::MohoDat => {
                        moho_shape(viseme_for(PhoneAlphabet::Arpabet, &p.phone).unwrap_or(Viseme::Sil))
                    }
                    _ => rhubarb_shape(&p.phone),
                };
                let shape_at =
                    |list: &[TimedPhone], t: f64| list.iter().find(|p| p.start_secs <= t && t < p.end_secs).map(shape);
                // A Moho file has no end time: its last mouth holds for a tenth of a second.
                let checked = if format == PhonemeFormat::MohoDat { track.len() - 1 } else { track.len() };
                for p in &track[..checked] {
                    let mid = 0.5 * (p.start_secs + p.end_secs);
                    assert_eq!(shape_at(&back, mid), Some(shape(p)), "{name} at {mid}\n{text}");
                }
            }
        }
    }
}

#[test]
fn rhubarb_shapes_read_back_as_the_same_shapes() {
    for shape in ["A", "B", "C", "D", "E", "F", "G", "H", "X"] {
        assert_eq!(rhubarb_shape(rhubarb_phone(shape).unwrap()), shape);
    }
}

#[test]
fn plain_tsv_reads_arpabet_with_stress_and_silence_labels() {
    let got = import_phonemes("# x\n0.0\t0.3\tsil\n0.3 0.4 AH0\n0.4 0.5 sp\n", PhonemeFormat::Tsv, 24.0, None).unwrap();
    assert_eq!(got, phones(&[(0.0, 0.3, "SIL"), (0.3, 0.4, "AH"), (0.4, 0.5, "SIL")]));
    let e = import_phonemes("0.0 0.3 SIL\n0.3 x AA\n", PhonemeFormat::Tsv, 24.0, None).unwrap_err();
    assert_eq!((e.line, e.column), (2, 5));
    let e = import_phonemes("0.0 0.3 SIL\n0.2 0.4 QQ\n", PhonemeFormat::Tsv, 24.0, None).unwrap_err();
    assert_eq!((e.line, e.column), (2, 9));
    assert!(
        import_phonemes("0.0 0.3 SIL\n0.2 0.4 AA\n", PhonemeFormat::Tsv, 24.0, None)
            .unwrap_err()
            .message
            .contains("before the previous")
    );
}

#[test]
fn hash_inside_a_symbol_is_not_a_comment() {
    let rows = tsv_rows("0.0 0.1 t# # a comment\n0.1 0.2 _\n").unwrap();
    assert_eq!(rows.iter().map(|r| r.phone).collect::<Vec<_>>(), vec!["t#", "_"]);
}

#[test]
fn rhubarb_tsv_json_and_xml_agree() {
    let tsv = "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tX\n";
    let json = r#"{"metadata": {"duration": 0.41}, "mouthCues": [
            {"start": 0.00, "end": 0.05, "value": "X"}, {"start": 0.05, "end": 0.27, "value": "D"},
            {"start": 0.27, "end": 0.31, "value": "C"}, {"start": 0.31, "end": 0.41, "value": "X"}]}"#;
    let xml = r#"<?xml version="1.0" encoding="utf-8"?>
<rhubarbResult><metadata><duration>0.41</duration></metadata><mouthCues>
<mouthCue start="0.00" end="0.05">X</mouthCue><mouthCue start="0.05" end="0.27">D</mouthCue>
<mouthCue start="0.27" end="0.31">C</mouthCue><mouthCue start="0.31" end="0.41">X</mouthCue>
</mouthCues></rhubarbResult>"#;
    let a = import_phonemes(tsv, PhonemeFormat::Tsv, 24.0, None).unwrap();
    let b = import_phonemes(json, PhonemeFormat::Json, 24.0, None).unwrap();
    let c = import_phonemes(xml, PhonemeFormat::RhubarbXml, 24.0, None).unwrap();
    assert_eq!(b, phones(&[(0.0, 0.05, "SIL"), (0.05, 0.27, "AA"), (0.27, 0.31, "EH"), (0.31, 0.41, "SIL")]));
    assert_eq!(c, b);
    assert_eq!(a[..3], b[..3]);
    let e = import_phonemes("0.00\tX\n0.05\tQ\n", PhonemeFormat::Tsv, 24.0, None).unwrap_err();
    assert_eq!((e.line, e.column), (2, 6));
    let e =
        import_phonemes("<a>\n<mouthCue start=\"x\" end=\"1\">A</mouthCue></a>", PhonemeFormat::RhubarbXml, 24.0, None)
            .unwrap_err();
    assert_eq!(e.line, 2);
}

#[test]
fn moho_switch_files_convert_frames_with_the_frame_rate() {
    let got =
        import_phonemes("MohoSwitch1\n1 rest\n13 MBP\n16 AI\n25 rest\n", PhonemeFormat::MohoDat, 24.0, None).unwrap();
    assert_eq!(got[1], TimedPhone::new(0.5, 0.625, "M"));
    assert_eq!(got[2].phone, "AA");
    let e = import_phonemes("MohoSwitch1\n1 rest\n5 XYZ\n", PhonemeFormat::MohoDat, 24.0, None).unwrap_err();
    assert_eq!((e.line, e.column), (3, 3));
    assert!(import_phonemes("1 rest\n", PhonemeFormat::MohoDat, 24.0, None).is_err());
}

const LONG_TEXTGRID: &str = r#"File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.6
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.6
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = ""
        intervals [2]:
            xmin = 0.2
            xmax = 0.6
            text = "hi"
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.6
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = ""
        intervals [2]:
            xmin = 0.2
            xmax = 0.35
            text = "HH"
        intervals [3]:
            xmin = 0.35
            xmax = 0.6
            text = "AY1"
"#;

#[test]
fn textgrids_in_long_and_short_form_read_the_phones_tier() {
    let long = import_phonemes(LONG_TEXTGRID, PhonemeFormat::TextGrid, 24.0, None).unwrap();
    assert_eq!(long, phones(&[(0.0, 0.2, "SIL"), (0.2, 0.35, "HH"), (0.35, 0.6, "AY")]));
    let short = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n0.6\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0\n0.6\n3\n0\n0.2\n\"\"\n0.2\n0.35\n\"HH\"\n0.35\n0.6\n\"AY1\"\n";
    assert_eq!(import_phonemes(short, PhonemeFormat::TextGrid, 24.0, None).unwrap(), long);
    let e = import_phonemes(&short.replace("\"AY1\"", "\"QQ\""), PhonemeFormat::TextGrid, 24.0, None).unwrap_err();
    assert_eq!(e.line, 19, "{e}");
    assert!(
        import_phonemes(&short[..short.len() - 10], PhonemeFormat::TextGrid, 24.0, None)
            .unwrap_err()
            .message
            .contains("truncated")
    );
    let words = import_phonemes(LONG_TEXTGRID, PhonemeFormat::TextGrid, 24.0, Some("nope"));
    assert!(words.is_err());
}

#[test]
fn htk_and_festival_labels() {
    let htk =
        import_phonemes("0 2000000 sil\n2000000 3500000 hh\n3500000 6000000 ay\n", PhonemeFormat::Lab, 24.0, None)
            .unwrap();
    assert_eq!(htk, phones(&[(0.0, 0.2, "SIL"), (0.2, 0.35, "HH"), (0.35, 0.6, "AY")]));
    let fest = import_phonemes(
        "separator ;\nnfields 1\n#\n0.200 125 pau\n0.350 125 hh\n0.600 125 ay\n",
        PhonemeFormat::Lab,
        24.0,
        None,
    )
    .unwrap();
    assert_eq!(fest, htk);
    let e = import_phonemes("separator ;\n#\n0.2 125 pau\nx 125 hh\n", PhonemeFormat::Lab, 24.0, None).unwrap_err();
    assert_eq!((e.line, e.column), (4, 1));
}

#[test]
fn exports_read_back() {
    let track = phones(&[(0.0, 0.2, "SIL"), (0.2, 0.35, "HH"), (0.35, 0.6, "AY"), (0.6, 0.7, "M")]);
    for f in [PhonemeFormat::Tsv, PhonemeFormat::Json] {
        let text = export_phonemes(&track, f, 24.0).unwrap();
        assert_eq!(import_phonemes(&text, f, 24.0, None).unwrap(), track, "{f:?}");
    }
    // Times as an aligner gives them are written to the millisecond, in JSON as in TSV.
    let aligned = phones(&[(0.0, 0.316_589_999_999_999_9, "SIL"), (0.316_589_999_999_999_9, 0.4403, "DH")]);
    let json = export_phonemes(&aligned, PhonemeFormat::Json, 24.0).unwrap();
    assert!(json.contains("\"end\": 0.317,") && json.contains("\"end\": 0.44,"), "{json}");
    let tsv = export_phonemes(&aligned, PhonemeFormat::Tsv, 24.0).unwrap();
    assert_eq!(tsv, "0.000\t0.317\tSIL\n0.317\t0.440\tDH\n");
    let dat = export_phonemes(&track, PhonemeFormat::MohoDat, 24.0).unwrap();
    assert!(dat.starts_with("MohoSwitch1\n1 rest\n6 etc\n9 AI\n15 MBP\n"), "{dat}");
    assert!(import_phonemes(&dat, PhonemeFormat::MohoDat, 24.0, None).is_ok());
}

#[test]
fn a_phone_ending_past_the_longest_track_is_refused_with_its_line() {
    let e = import_phonemes("0 0.5 SIL\n0.5 10000000 AA\n", PhonemeFormat::Tsv, 25.0, None).unwrap_err();
    assert_eq!(e.line, 2, "{e}");
    assert!(e.message.contains("at most 4 hours"), "{e}");
    let e = import_phonemes("0 0.5 SIL\n0.5 inf AA\n", PhonemeFormat::Tsv, 25.0, None).unwrap_err();
    assert_eq!(e.line, 2, "{e}");
}
