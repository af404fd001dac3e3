//! The page holds every part without network references; the histogram counts.

use super::*;
use crate::report::tests::sample_report;

#[test]
fn page_is_self_contained_and_has_every_part() {
    let r = sample_report();
    let page = render(
        &r,
        &crate::report::tests::sample_surfaces(),
        &[0.001, -0.002, 0.3, f32::NAN],
    );
    assert!(
        !page.to_lowercase().contains("http"),
        "network reference in the page"
    );
    assert!(!page.contains("<link") && !page.contains("src="));
    for part in [
        "OUT OF LIMITS",
        "Registration",
        "Plan (from above)",
        "Elevation from the south",
        "Elevation from the east",
        "class=\"sortable\"",
        "Envelope",
        "Elements",
        "Zones",
        "Point-to-design distances",
        "url(#hatch)",
        "stroke-dasharray",
        ">w1:0</text>",
    ] {
        assert!(page.contains(part), "missing {part}");
    }
}

#[test]
fn histogram_counts() {
    let (bins, below, above) =
        histogram_bins(&[0.0, 0.001, 0.0019, -0.0001, -0.06, 0.05, f32::NAN]);
    assert_eq!((below, above), (1, 1));
    assert_eq!(bins[25], 3); // [0, 2 mm)
    assert_eq!(bins[24], 1); // [-2, 0) mm
    assert_eq!(bins.iter().sum::<usize>(), 4);
    assert_eq!(bins[25], bins.iter().copied().max().unwrap_or(0));
}
