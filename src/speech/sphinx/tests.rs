use super::*;

const HEADER: &[u8] = b"s3\nversion 0.1\nn_sen 3\nendhdr\n";

/// A senone dump of `frames` frames of `senones` scores, frame f's scores all f.
fn dump(senones: usize, frames: usize) -> Vec<u8> {
    let mut out = HEADER.to_vec();
    out.extend_from_slice(&0x1122_3344u32.to_le_bytes());
    for f in 0..frames {
        out.extend_from_slice(&(senones as i16).to_le_bytes());
        for _ in 0..senones {
            out.extend_from_slice(&(f as i16).to_le_bytes());
        }
    }
    out
}

/// Reads a frame as PocketSphinx does (its count, then its scores); None at the end.
///
/// SAFETY: `fh` is an open stream.
unsafe fn read_frame(fh: *mut libc::FILE, senones: usize) -> Option<Vec<i16>> {
    let mut count = 0i16;
    let mut scores = vec![0i16; senones];
    unsafe {
        if libc::fread((&raw mut count).cast(), 2, 1, fh) != 1 {
            return None;
        }
        assert_eq!(count as usize, senones);
        assert_eq!(libc::fread(scores.as_mut_ptr().cast(), 2, senones, fh), senones);
    }
    Some(scores)
}

#[test]
fn a_score_stream_reads_again_the_frame_whose_end_was_told_and_goes_on_in_order() {
    // Frames larger than glibc's default buffer and smaller than ours, and a few of each.
    for senones in [3, 5000, 5138] {
        let (send, receive) = std::sync::mpsc::sync_channel::<Vec<u8>>(4);
        let bytes = dump(senones, 600);
        let writer = std::thread::spawn(move || {
            // Blocks cut anywhere: the header split, frames split across blocks.
            for block in bytes.chunks(7777) {
                if send.send(block.to_vec()).is_err() {
                    return;
                }
            }
        });
        let stream = Box::into_raw(Box::new(ScoreStream::new(receive, senones)));
        let mut buffer = vec![0u8; SCORE_BUFFER_BYTES];
        let functions =
            CookieFunctions { read: Some(score_stream_read), write: None, seek: Some(score_stream_seek), close: None };
        // SAFETY: as in `decode_scores_from`: the stream lives until after fclose, and the
        // buffer too.
        unsafe {
            let fh = fopencookie(stream.cast(), c"r".as_ptr(), functions);
            assert!(!fh.is_null());
            assert_eq!(libc::setvbuf(fh, buffer.as_mut_ptr().cast(), libc::_IOFBF, buffer.len()), 0);
            let mut header = vec![0u8; HEADER.len() + 4];
            assert_eq!(libc::fread(header.as_mut_ptr().cast(), 1, header.len(), fh), header.len());
            // The phone-loop lookahead's pattern: read frame f in order, note where it
            // ends, and read frame f - 5 again from its noted end.
            let mut told = Vec::new();
            let mut f = 0;
            while let Some(scores) = read_frame(fh, senones) {
                assert!(scores.iter().all(|&s| s as usize == f), "frame {f} in order");
                told.push(libc::ftell(fh));
                if f >= 5 {
                    assert_eq!(libc::fseek(fh, told[f - 5], libc::SEEK_SET), 0);
                    let again = read_frame(fh, senones).expect("the frame again");
                    assert!(again.iter().all(|&s| s as usize == f - 5), "frame {} again, at {f}", f - 5);
                }
                f += 1;
            }
            assert_eq!(f, 600);
            // A frame long forgotten, or a place never told, cannot be read again, and the
            // input ends there.
            assert_ne!(libc::fseek(fh, told[0], libc::SEEK_SET), 0);
            assert_ne!(libc::fseek(fh, 12345, libc::SEEK_SET), 0);
            assert!(read_frame(fh, senones).is_none());
            assert!((*stream).failed);
            libc::fclose(fh);
            drop(Box::from_raw(stream));
        }
        writer.join().unwrap();
    }
}
