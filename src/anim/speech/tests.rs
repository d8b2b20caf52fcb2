use super::*;

fn set() -> VisemeSet {
    VisemeSet::bundled().unwrap()
}

fn resolve(labels: Labels, cues: &[(f64, Option<f64>, &str)]) -> Result<SpeechTrack> {
    let raw = RawTrack {
        labels,
        cues: cues
            .iter()
            .enumerate()
            .map(|(i, &(start, end, label))| RawCue {
                line: i + 1,
                start,
                end,
                label: label.to_string(),
            })
            .collect(),
    };
    SpeechTrack::resolve(Path::new("t.txt"), &raw, &set())
}

fn spans(t: &SpeechTrack) -> Vec<(f64, f64, &str)> {
    t.cues
        .iter()
        .map(|c| (c.start, c.end, c.shape.as_str()))
        .collect()
}

#[test]
fn rhubarb_cues_last_until_the_next_and_the_last_is_held_briefly() {
    let t = resolve(
        Labels::Shapes,
        &[(0.0, None, "X"), (0.2, None, "D"), (0.5, None, "X")],
    )
    .unwrap();
    assert_eq!(
        spans(&t),
        [
            (0.0, 0.2, "X"),
            (0.2, 0.5, "D"),
            (0.5, 0.5 + LAST_CUE_HOLD_S, "X")
        ]
    );
}

#[test]
fn phonemes_map_to_shapes_and_gaps_and_the_lead_in_become_rest() {
    let t = resolve(
        Labels::Phonemes,
        &[
            (0.1, Some(0.2), "M"),
            (0.2, Some(0.4), "AA1"),
            (0.5, Some(0.6), "sil"),
        ],
    )
    .unwrap();
    assert_eq!(
        spans(&t),
        [
            (0.0, 0.1, "X"),
            (0.1, 0.2, "A"),
            (0.2, 0.4, "D"),
            (0.4, 0.5, "X"),
            (0.5, 0.6, "X")
        ]
    );
    assert!((t.duration() - 0.6).abs() < 1e-12);
}

fn refusal(labels: Labels, cues: &[(f64, Option<f64>, &str)]) -> String {
    resolve(labels, cues).unwrap_err().to_string()
}

#[test]
fn an_unknown_shape_or_phoneme_is_refused_naming_the_line_and_label() {
    assert_eq!(
        refusal(Labels::Shapes, &[(0.0, None, "X"), (0.1, None, "Q")]),
        "t.txt: line 2: unknown mouth shape 'Q'"
    );
    assert_eq!(
        refusal(Labels::Phonemes, &[(0.0, Some(0.1), "QH1")]),
        "t.txt: line 1: unknown phoneme 'QH1'"
    );
}

#[test]
fn times_out_of_order_are_refused_at_the_later_line() {
    assert_eq!(
        refusal(
            Labels::Shapes,
            &[(0.0, None, "X"), (0.5, None, "A"), (0.3, None, "B")]
        ),
        "t.txt: line 3: time 0.3 is not after the previous cue's 0.5 (times out of order)"
    );
    assert_eq!(
        refusal(Labels::Shapes, &[(0.0, None, "X"), (0.0, None, "A")]),
        "t.txt: line 2: time 0 is not after the previous cue's 0 (times out of order)"
    );
    assert_eq!(
        refusal(
            Labels::Phonemes,
            &[(0.5, Some(0.6), "M"), (0.1, Some(0.2), "B")]
        ),
        "t.txt: line 2: time 0.1 is before the previous cue's 0.5 (times out of order)"
    );
}

#[test]
fn overlapping_or_empty_intervals_are_refused() {
    assert_eq!(
        refusal(
            Labels::Phonemes,
            &[(0.0, Some(0.3), "M"), (0.2, Some(0.4), "AA")]
        ),
        "t.txt: line 2: interval 0.2..0.4 overlaps the previous one, which ends at 0.3"
    );
    assert_eq!(
        refusal(Labels::Phonemes, &[(0.2, Some(0.2), "M")]),
        "t.txt: line 1: end time 0.2 is not after the start time 0.2"
    );
}

#[test]
fn nan_negative_or_endless_times_are_refused() {
    assert_eq!(
        refusal(Labels::Shapes, &[(f64::NAN, None, "X")]),
        "t.txt: line 1: start time NaN is not a number >= 0"
    );
    assert_eq!(
        refusal(Labels::Phonemes, &[(-0.1, Some(0.2), "M")]),
        "t.txt: line 1: start time -0.1 is not a number >= 0"
    );
    assert_eq!(
        refusal(Labels::Phonemes, &[(0.0, Some(f64::INFINITY), "M")]),
        "t.txt: line 1: end time inf is not a number"
    );
    assert_eq!(
        refusal(Labels::Phonemes, &[(0.0, Some(700.0), "M")]),
        "t.txt: line 1: time 700 exceeds the longest track, 600 s"
    );
    assert_eq!(refusal(Labels::Shapes, &[]), "t.txt: holds no cues");
}

#[test]
fn the_format_is_sniffed_from_the_content_and_the_extension_only_breaks_ties() {
    let p = Path::new("track.txt");
    let sniff = |text: &str| SpeechFormat::sniff(p, text);
    assert_eq!(
        sniff("File type = \"ooTextFile\"\nObject class"),
        Some(SpeechFormat::TextGrid)
    );
    assert_eq!(
        sniff("  {\"mouthCues\": []}"),
        Some(SpeechFormat::RhubarbJson)
    );
    assert_eq!(
        sniff("# made by rhubarb\n0.00\tX\n"),
        Some(SpeechFormat::RhubarbTsv)
    );
    assert_eq!(sniff("0.0\t0.1\tsil\n"), Some(SpeechFormat::Phones));
    assert_eq!(sniff("0.0 0.1 sil\n"), Some(SpeechFormat::Phones));
    assert_eq!(sniff("just some words here\n"), None);
    assert_eq!(
        SpeechFormat::sniff(Path::new("a.TextGrid"), ""),
        Some(SpeechFormat::TextGrid)
    );
    assert_eq!(SpeechFormat::sniff(Path::new("a.wav"), ""), None);
}

#[test]
fn utf16_text_with_a_byte_order_mark_and_a_utf8_mark_are_read() {
    let p = Path::new("g.TextGrid");
    let mut le = vec![0xFF, 0xFE];
    le.extend("0.0\tX".encode_utf16().flat_map(u16::to_le_bytes));
    assert_eq!(decode_text(p, &le).unwrap(), "0.0\tX");
    let mut be = vec![0xFE, 0xFF];
    be.extend("ah".encode_utf16().flat_map(u16::to_be_bytes));
    assert_eq!(decode_text(p, &be).unwrap(), "ah");
    assert_eq!(decode_text(p, b"\xEF\xBB\xBF0.0\tX").unwrap(), "0.0\tX");
    let err = decode_text(p, b"0.0\t\xFF").unwrap_err().to_string();
    assert_eq!(err, "g.TextGrid: is not UTF-8 text (byte 4)");
}

#[test]
fn a_track_file_is_read_sniffed_and_resolved_and_a_format_override_wins() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hello.tsv");
    std::fs::write(&path, "0.00\tX\n0.10\tC\n0.30\tA\n0.40\tX\n").unwrap();
    let t = SpeechTrack::load(&path, None, &set()).unwrap();
    let shapes: Vec<&str> = t.cues.iter().map(|c| c.shape.as_str()).collect();
    assert_eq!(shapes, ["X", "C", "A", "X"]);
    let err = SpeechTrack::load(&path, Some(SpeechFormat::Phones), &set())
        .unwrap_err()
        .to_string();
    assert!(
        err.ends_with(
            "hello.tsv: line 1: 2 fields where a phoneme table has three (start, end, phoneme)"
        ),
        "{err}"
    );
}

#[test]
fn a_track_above_the_sequence_limit_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.tsv");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(crate::io::MAX_SEQUENCE_BYTES + 1).unwrap();
    let err = SpeechTrack::load(&path, None, &set())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("huge.tsv") && err.contains("sequence limit"),
        "{err}"
    );
}
