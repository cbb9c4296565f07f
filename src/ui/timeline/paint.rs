//! Painting the timeline's tracks, from where its rows and lanes are this frame: the ruler, the
//! selected range, the waveform, phonemes, episode envelopes (dimmed where covered), the result
//! track, affect keys, blinks, FAP curves and the playhead. Nothing here changes state.

use super::*;

/// The timeline's rectangle, its tracks' part (right of the row names), and each row's.
#[derive(Clone, Copy)]
pub(super) struct Rows {
    pub rect: Rect,
    pub content: Rect,
    pub ruler: Rect,
    pub wave: Rect,
    pub phon: Rect,
    pub emo: Rect,
    pub result: Rect,
    pub affect: Rect,
    pub blink: Rect,
}

impl TimelineState {
    /// Paints every track (the row names are painted with the rows' layout).
    pub(super) fn paint(
        &self,
        ui: &egui::Ui,
        painter: &egui::Painter,
        rows: &Rows,
        axis: Axis,
        (lane_of, lane_count, layout): (&[usize], usize, LaneLayout),
        (input, plot): (&TimelineInput<'_>, &super::curves::Plot),
    ) {
        let Rows { rect, content, ruler, wave, phon, emo, result, affect, blink } = *rows;
        let clip = input.clip;
        let fps = clip.fps;
        let visuals = ui.visuals().clone();
        let lane_px = layout.lane_px;
        let content_painter = painter.with_clip_rect(content);
        let text_colour = visuals.text_color();
        let weak = visuals.weak_text_color();

        // Ruler ticks: about one label every 80 px.
        let step = [0.04, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 60.0]
            .into_iter()
            .find(|s| s * f64::from(axis.px_per_sec) >= 80.0)
            .unwrap_or(120.0);
        let first = (axis.scroll_secs / step).floor() as i64;
        let last = (axis.t(rect.right()) / step).ceil() as i64;
        for k in first..=last {
            let t = k as f64 * step;
            let x = axis.x(t);
            content_painter.line_segment(
                [Pos2::new(x, ruler.bottom() - 6.0), Pos2::new(x, ruler.bottom())],
                Stroke::new(1.0, weak),
            );
            content_painter.text(
                Pos2::new(x + 3.0, ruler.top() + 2.0),
                Align2::LEFT_TOP,
                format!("{t:.2}s  {}", (t * fps).round() as i64),
                FontId::monospace(10.0),
                weak,
            );
        }
        // The end of the clip.
        let end_x = axis.x(input.duration_secs);
        content_painter.rect_filled(
            Rect::from_min_max(Pos2::new(end_x, rect.top()), rect.max),
            0.0,
            theme::PAST_THE_END,
        );

        // Frame range.
        if let Some((a, b)) = self.range {
            let r = Rect::from_x_y_ranges(axis.x(a as f64 / fps)..=axis.x(b as f64 / fps), rect.y_range());
            content_painter.rect_filled(r, 0.0, theme::RANGE_FILL);
        }

        // Waveform.
        if let Some(peaks) = input.peaks {
            let mid = wave.center().y;
            let half = wave.height() * 0.45;
            let x0 = content.left().max(axis.x(0.0));
            let mut x = x0;
            // One mesh of one-pixel columns (two triangles each) rather than a feathered line
            // segment per column: on a software rasteriser triangles cost frames per second.
            let mut mesh = egui::Mesh::default();
            while x < content.right() {
                let (t0, t1) = (axis.t(x), axis.t(x + 1.0));
                let (i0, i1) = (
                    (t0 / peaks.bucket_secs) as usize,
                    ((t1 / peaks.bucket_secs) as usize).max((t0 / peaks.bucket_secs) as usize + 1),
                );
                if i0 >= peaks.buckets.len() {
                    break;
                }
                let (lo, hi) = peaks.buckets[i0..i1.min(peaks.buckets.len())]
                    .iter()
                    .fold((0f32, 0f32), |(l, h), (a, b)| (l.min(*a), h.max(*b)));
                let (top, bottom) = (mid - hi * half, (mid - lo * half).max(mid - hi * half + 1.0));
                mesh.add_colored_rect(
                    Rect::from_min_max(Pos2::new(x.floor(), top), Pos2::new(x.floor() + 1.0, bottom)),
                    theme::WAVEFORM,
                );
                x += 1.0;
            }
            content_painter.add(egui::Shape::mesh(mesh));
        } else {
            content_painter.text(
                Pos2::new(axis.left + 8.0, wave.center().y),
                Align2::LEFT_CENTER,
                "no audio",
                FontId::proportional(11.0),
                weak,
            );
        }

        // Phonemes.
        for (i, seg) in input.phonemes.iter().enumerate() {
            let (x0, x1) = (axis.x(seg.0), axis.x(seg.1));
            if x1 < content.left() || x0 > content.right() {
                continue;
            }
            let class = viseme_for(clip.phonemes.alphabet, seg.phone()).map_or(0, |v| v.number());
            let r = Rect::from_x_y_ranges(x0..=x1, (phon.top() + 3.0)..=(phon.bottom() - 3.0));
            content_painter.rect_filled(r, 2.0, theme::viseme_colour(class));
            if self.selection == Selection::Phoneme(i) {
                content_painter.rect_stroke(r, 2.0, Stroke::new(1.5, theme::SELECTION), StrokeKind::Inside);
            }
            // A strength set by hand: a bar along the bottom, as long as the strength's share of
            // the most there is, and the factor beside the label where it fits.
            let strength = if clip.phonemes.strengths.is_empty() { 1.0 } else { clip.phonemes.strength_of(seg) };
            let mut label = self.view.phoneme_labels.label(clip.phonemes.alphabet, seg.phone()).to_string();
            if strength != 1.0 {
                let share = (strength / crate::clip::layers::Articulation::MAX) as f32;
                let bar = Rect::from_min_max(
                    Pos2::new(r.left(), r.bottom() - 3.0),
                    Pos2::new(r.left() + r.width() * share, r.bottom()),
                );
                content_painter.rect_filled(bar, 0.0, theme::KEY_SELECTED);
                if r.width() > 44.0 {
                    label = format!("{label} x{strength:.1}");
                }
            }
            if r.width() > 14.0 {
                content_painter.text(r.center(), Align2::CENTER_CENTER, label, FontId::monospace(10.0), theme::ON_DARK);
            }
        }

        // Episodes: the reaction-curve envelope, coloured and named by the emotion, as tall as
        // it is intense, dimmed where another episode covers it.
        let gamma = clip.gamma;
        let content_painter_all = content_painter.clone();
        let content_painter = content_painter_all.with_clip_rect(emo.intersect(content));
        for (i, e) in clip.episodes.iter().enumerate() {
            let Some(k) = episode_knees(e, fps) else { continue };
            // Off to either side: nothing to draw (a long clip has thousands).
            if axis.x(k[3]) < content.left() - 4.0 || axis.x(k[0]) > content.right() + 4.0 {
                continue;
            }
            let lane = lane_of.get(i).copied().unwrap_or(0);
            let bottom = emo.top() + layout.top(lane) + lane_px - 3.0;
            if bottom < emo.top() || bottom - lane_px > emo.bottom() {
                continue;
            }
            let axes = e.emotion.axes().unwrap_or([0.0; 4]).map(|a| a * e.intensity);
            let top = bottom - (lane_px - 6.0) * envelope_height(axes, gamma);
            let colour = theme::emotion_colour(axes);
            let pts = vec![
                Pos2::new(axis.x(k[0]), bottom),
                Pos2::new(axis.x(k[1]), top),
                Pos2::new(axis.x(k[2]), top),
                Pos2::new(axis.x(k[3]), bottom),
            ];
            let selected = self.selection == Selection::Episode(i);
            content_painter.add(egui::Shape::convex_polygon(
                pts.clone(),
                colour.gamma_multiply(0.75),
                Stroke::new(if selected { 2.0 } else { 1.0 }, if selected { theme::SELECTION } else { colour }),
            ));
            for p in &pts {
                content_painter.circle_filled(*p, 2.5, colour);
            }
            let lane_top = bottom + 3.0 - lane_px;
            for (a, b) in covered_runs(input.emotions, i, k, fps) {
                let r = Rect::from_x_y_ranges(axis.x(a as f64 / fps)..=axis.x(b as f64 / fps), lane_top..=bottom);
                content_painter.rect_filled(r, 0.0, visuals.extreme_bg_color.gamma_multiply(0.7));
            }
            if axis.x(k[3]) < content.left() + 30.0 {
                continue;
            }
            content_painter.text(
                Pos2::new(axis.x(k[1]).max(content.left()) + 4.0, bottom - (lane_px * 0.27).min(8.0)),
                Align2::LEFT_CENTER,
                episode_title(e),
                FontId::proportional(if lane_px < 24.0 { 9.5 } else { 11.0 }),
                theme::ON_FILL,
            );
        }
        let content_painter = content_painter_all;
        // More lanes than the row shows: a thumb on the row's right edge says where.
        let lanes_px = lane_px * lane_count as f32;
        if lanes_px > emo.height() + 0.5 {
            let span = emo.height() * emo.height() / lanes_px;
            let at = emo.top() + self.lane_scroll_px / lanes_px * emo.height();
            let thumb = Rect::from_x_y_ranges((emo.right() - 5.0)..=(emo.right() - 2.0), at..=(at + span));
            content_painter.rect_filled(thumb, 1.5, weak);
        }

        // The result: the emotion on the face at each frame, coloured by its families, as
        // strong as it is intense, named where there is room.
        let visible = |first: usize, end: usize| {
            axis.x(end as f64 / fps) >= content.left() && axis.x(first as f64 / fps) <= content.right()
        };
        let mut mesh = egui::Mesh::default();
        let runs = input.result_runs;
        for run in runs.iter().filter(|r| visible(r.first, r.end)) {
            let (x0, x1) = (axis.x(run.first as f64 / fps), axis.x(run.end as f64 / fps));
            let r = Rect::from_x_y_ranges(x0..=x1, (result.top() + 3.0)..=(result.bottom() - 3.0));
            if run.strength > 0.0 {
                let alpha = (0.25 + 0.75 * (run.strength / gamma as f32).min(1.0)).clamp(0.0, 1.0);
                mesh.add_colored_rect(r, theme::emotion_colour(run.axes).gamma_multiply(alpha));
            }
        }
        content_painter.add(egui::Shape::mesh(mesh));
        for run in runs.iter().filter(|r| visible(r.first, r.end) && r.strength > 0.0) {
            let (x0, x1) = (axis.x(run.first as f64 / fps), axis.x(run.end as f64 / fps));
            let text = run_label(run);
            if x1 - x0 > 5.5 * text.len() as f32 + 8.0 {
                content_painter.text(
                    Pos2::new(x0.max(content.left()) + 4.0, result.center().y),
                    Align2::LEFT_CENTER,
                    text,
                    FontId::proportional(10.0),
                    theme::ON_FILL,
                );
            }
        }

        // Affect keys.
        for (i, key) in clip.character.keys.iter().enumerate() {
            let c = Pos2::new(axis.x(key.time_secs), affect.center().y);
            let s = 6.0;
            let selected = self.selection == Selection::AffectKey(i);
            content_painter.add(egui::Shape::convex_polygon(
                vec![c + Vec2::new(0.0, -s), c + Vec2::new(s, 0.0), c + Vec2::new(0.0, s), c + Vec2::new(-s, 0.0)],
                theme::AFFECT_KEY,
                Stroke::new(if selected { 2.0 } else { 1.0 }, if selected { theme::SELECTION } else { theme::ON_FILL }),
            ));
        }

        // Blinks: automatic (grey) and placed by hand (white).
        for t in input.blinks_secs {
            let x = axis.x(f64::from(*t));
            let selected = self.selection == Selection::AutoBlink((f64::from(*t) * 1000.0).round() as u64);
            content_painter.line_segment(
                [Pos2::new(x, blink.top() + 4.0), Pos2::new(x, blink.bottom() - 4.0)],
                Stroke::new(if selected { 3.0 } else { 2.0 }, if selected { theme::SELECTION } else { theme::BLINK }),
            );
        }
        for (i, t) in clip.nonverbal.extra_blinks_secs.iter().enumerate() {
            let x = axis.x(*t);
            let selected = self.selection == Selection::ExtraBlink(i);
            content_painter.circle_filled(
                Pos2::new(x, blink.center().y),
                if selected { 5.0 } else { 4.0 },
                theme::ON_DARK,
            );
        }

        self.paint_curves(painter, &content_painter, plot, input, &visuals);

        // Playhead.
        let px = axis.x(input.playhead_secs);
        content_painter
            .line_segment([Pos2::new(px, rect.top()), Pos2::new(px, rect.bottom())], Stroke::new(2.0, theme::PLAYHEAD));
        content_painter.text(
            Pos2::new(px + 4.0, ruler.bottom() - 2.0),
            Align2::LEFT_BOTTOM,
            format!("{}", (input.playhead_secs * fps + 1e-9).floor() as i64),
            FontId::monospace(10.0),
            text_colour,
        );
    }
}
