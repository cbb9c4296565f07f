use super::*;
use crate::clip::model::PhonemeTrack;
use crate::mpeg4::PhoneAlphabet;

fn joy() -> Episode {
    Episode::at(EmotionSpec::Named("joy".into()), 1.0, 0.5, 2.0, 1.0)
}

#[test]
fn dragging_an_episode_body_moves_it_and_its_edges_reshape_it() {
    let e = joy();
    let moved = drag_episode(&e, EpisodePart::Body, 2.0, 2.5, 25.0);
    assert_eq!(episode_knees(&moved, 25.0).unwrap(), [1.5, 2.0, 4.0, 5.0]);
    let start = drag_episode(&e, EpisodePart::Start, 1.0, 0.8, 25.0);
    let k = episode_knees(&start, 25.0).unwrap();
    assert!((k[0] - 0.8).abs() < 1e-9 && (k[1] - 1.5).abs() < 1e-9 && (k[3] - 4.5).abs() < 1e-9, "{k:?}");
    let onset = drag_episode(&e, EpisodePart::Onset, 1.5, 2.0, 25.0);
    let k = episode_knees(&onset, 25.0).unwrap();
    assert!((k[1] - 2.0).abs() < 1e-9 && (k[2] - 3.5).abs() < 1e-9, "{k:?}");
    let end = drag_episode(&e, EpisodePart::End, 4.5, 6.0, 25.0);
    assert!((episode_knees(&end, 25.0).unwrap()[3] - 6.0).abs() < 1e-9);
    // Dragging past the other knees clamps instead of making negative times.
    let crushed = drag_episode(&e, EpisodePart::Decay, 3.5, 0.0, 25.0);
    assert!(crushed.sustain_secs.unwrap() >= 0.0 && crushed.decay_secs >= 0.0);
}

#[test]
fn frame_range_episodes_stay_frame_ranges_when_dragged() {
    let mut e = joy();
    e.start_secs = None;
    e.sustain_secs = None;
    e.frames = Some([25, 100]);
    let moved = drag_episode(&e, EpisodePart::Body, 2.0, 3.0, 25.0);
    assert_eq!(moved.frames, Some([50, 125]));
    let end = drag_episode(&e, EpisodePart::End, 4.0, 5.0, 25.0);
    assert_eq!(end.frames, Some([25, 125]));
}

#[test]
fn a_phoneme_boundary_moves_within_its_two_segments() {
    let segs = vec![PhonemeSegment(0.0, 0.2, "HH".into()), PhonemeSegment(0.2, 0.5, "AH".into())];
    let moved = move_boundary(&segs, 0, 0.3);
    assert_eq!((moved[0].1, moved[1].0), (0.3, 0.3));
    let clamped = move_boundary(&segs, 0, 9.0);
    assert!(clamped[0].1 < 0.5 && clamped[1].0 == clamped[0].1);
    // A hand edit inlines the track and keeps the words it was made from and the strengths.
    let strengths = vec![crate::clip::model::PhonemeStrength { time_secs: 0.2, strength: 1.8 }];
    let track = PhonemeTrack {
        alphabet: PhoneAlphabet::Espeak,
        file: Some("speech.tsv".into()),
        words: Some("ha".into()),
        segments: Vec::new(),
        strengths: strengths.clone(),
    };
    let edited = edited_track(&track, moved.clone());
    assert_eq!(edited.strengths, strengths);
    assert_eq!(
        (edited.alphabet, edited.file, edited.words, edited.segments),
        (PhoneAlphabet::Espeak, None, Some("ha".into()), moved)
    );
}

#[test]
fn zooming_keeps_the_time_under_the_pointer() {
    let mut s = TimelineState::default();
    s.view.scroll_secs = 1.0;
    let axis = |s: &TimelineState| Axis { left: 0.0, px_per_sec: s.view.px_per_sec, scroll_secs: s.view.scroll_secs };
    let x = axis(&s).x(3.0);
    s.zoom_about(3.0, 2.0);
    assert!((axis(&s).x(3.0) - x).abs() < 1e-3);
}

/// A clip where grief is set on frames 25..75 and amazement (blend) starts inside them.
fn overridden() -> Clip {
    let mut c = Clip::new(25.0);
    c.nonverbal.blinks = false;
    let mut grief = Episode::at(EmotionSpec::Named("grief".into()), 0.0, 0.1, 0.0, 0.1);
    grief.start_secs = None;
    grief.sustain_secs = None;
    grief.frames = Some([25, 75]);
    grief.mode = crate::emotion::EpisodeMode::Override;
    c.episodes = vec![grief, Episode::at(EmotionSpec::Named("amazement".into()), 1.5, 0.1, 2.0, 0.2)];
    c
}

#[test]
fn the_result_track_names_what_each_frame_shows_and_which_episode_shapes_it() {
    let clip = overridden();
    let emotions = crate::synth::Synthesizer::new(&clip, &[]).unwrap().emotion_track();
    let runs = result_runs(&emotions);
    let at = |f: usize| runs.iter().find(|r| r.first <= f && f < r.end).unwrap();
    assert_eq!((at(10).name.as_str(), at(10).lead), ("neutral", None));
    assert_eq!((at(60).name.as_str(), at(60).lead), ("grief", Some(0)), "the override wins inside the range");
    assert_eq!((at(85).name.as_str(), at(85).lead), ("amazement", Some(1)));
    assert!(at(60).strength > 1.4);
    assert_eq!(runs.last().unwrap().end, emotions.len());
    assert!(runs.windows(2).all(|w| w[0].end == w[1].first), "the runs tile the clip");
    // The later surprise is dimmed where the range covers it, and only there.
    let k = episode_knees(&clip.episodes[1], clip.fps).unwrap();
    let covered = covered_runs(&emotions, 1, k, clip.fps);
    assert_eq!(covered.len(), 1, "{covered:?}");
    let (a, b) = covered[0];
    assert!(a <= 39 && (74..=79).contains(&b), "{covered:?}");
    assert!(covered_runs(&emotions, 0, episode_knees(&clip.episodes[0], clip.fps).unwrap(), clip.fps).is_empty());
    let summary = frame_summary(60, &emotions[60], &clip);
    assert!(summary.contains("grief") && summary.contains("episode 1 (override)"), "{summary}");
}

#[test]
fn an_episode_with_a_label_shows_its_emotion_and_its_height_grows_with_intensity() {
    let mut e = joy();
    assert_eq!(episode_title(&e), "joy");
    e.label = Some("greeting".into());
    assert_eq!(episode_title(&e), "greeting (joy)");
    e.intensity = 1.5;
    assert_eq!(episode_title(&e), "greeting (ecstasy)");
    let h = |v: f64| envelope_height([v, 0.0, 0.0, 0.0], 2.0);
    assert!(h(0.3) < h(1.0) && h(1.0) < h(2.0) && h(2.0) == 1.0 && h(0.0) > 0.0);
}

#[test]
fn phonemes_are_labelled_as_phones_visemes_or_mouth_shapes() {
    use crate::mpeg4::PhoneAlphabet::{Arpabet, Espeak};
    assert_eq!(PhonemeLabels::Phones.label(Espeak, "tS"), "tS");
    assert_eq!(PhonemeLabels::Visemes.label(Espeak, "tS"), "CH");
    assert_eq!(PhonemeLabels::Visemes.label(Arpabet, "AA1"), "aa");
    assert_eq!(PhonemeLabels::MouthShapes.label(Arpabet, "M"), "A");
    assert_eq!(PhonemeLabels::MouthShapes.label(Espeak, "f"), "G");
    assert_eq!(PhonemeLabels::MouthShapes.label(Arpabet, "SIL"), "X");
    assert_eq!(PhonemeLabels::MouthShapes.label(Espeak, "_"), "X");
}

#[test]
fn lanes_narrow_to_fit_their_row_and_then_scroll() {
    let fit = LaneLayout::new(3, 90.0, 40.0);
    assert_eq!((fit.lane_px, fit.scroll_px), (LANE_HEIGHT, 0.0), "three lanes fit 90 px: no scroll");
    let narrow = LaneLayout::new(4, 90.0, 0.0);
    assert_eq!(narrow.lane_px, 22.5);
    let many = LaneLayout::new(12, 90.0, 500.0);
    assert_eq!(many.lane_px, MIN_LANE_PX);
    assert_eq!(many.scroll_px, 12.0 * MIN_LANE_PX - 90.0, "scrolled no further than the last lane");
    assert_eq!(many.top(11) + many.lane_px, 90.0, "the last lane ends at the row's bottom");
    assert_eq!(LaneLayout::new(12, 90.0, -5.0).scroll_px, 0.0);
}

#[test]
fn the_demo_s_result_track_keeps_the_authored_families_and_the_hover_says_what_the_character_does() {
    let doc = crate::ui::document::Document::open(&crate::assets::demo_clip()).unwrap();
    let clip = doc.clip();
    let emotions = crate::synth::Synthesizer::new(clip, doc.phonemes()).unwrap().emotion_track();
    let families = |v: crate::emotion::EmotionVector| {
        let name = crate::emotion::name_of(v);
        let mut f: Vec<_> = name.primary.iter().chain(&name.rest).map(|c| c.family).collect();
        f.sort_by_key(|f| f.name());
        f
    };
    let mut checked = 0;
    for (i, f) in emotions.iter().enumerate() {
        // A gain may lift an axis fading through the naming threshold; those frames are not
        // what a newcomer reads.
        if f.authored.axes().iter().any(|a| (0.02..0.2).contains(&a.abs())) {
            continue;
        }
        // Only what the author set shows: the character's mood adds no family of its own.
        assert_eq!(families(f.emotion), families(f.authored), "frame {i}: {f:?}");
        checked += usize::from(!families(f.authored).is_empty());
    }
    assert!(checked > 150, "{checked} frames with an emotion");
    // The first line's joy, strengthened by the extravert's personality: the hover says so.
    let summary = frame_summary(40, &emotions[40], clip);
    assert!(summary.contains("authored joy"), "{summary}");
    assert!(summary.contains("the character's personality strengthens joy"), "{summary}");
    assert!(summary.contains("% of it is the character's"), "{summary}");
}
