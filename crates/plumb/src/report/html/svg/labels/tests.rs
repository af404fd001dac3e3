//! Label placement: readable, never stacked, urgent first, and the same every time.

use super::super::{layout, view_labels, view_list};
use super::*;
use crate::design::{Design, Surface};
use crate::geom::{PlaneFrame, Point2, Point3, UnitVector3, Vector3};
use crate::report::design_surface_report;
use crate::report::tests::{sample_report, sample_surfaces};

/// A square `side` m wide facing up, centred on `c` at height `z`.
fn slab(id: &str, c: [f64; 2], z: f64, side: f64) -> Surface {
    let o = Point3::new(c[0], c[1], z);
    let frame = PlaneFrame::with_surface_axes(o, UnitVector3::new_normalize(Vector3::z()));
    let h = side / 2.0;
    Surface {
        id: id.into(),
        element: 0,
        frame,
        rings: vec![vec![
            Point2::new(-h, -h),
            Point2::new(h, -h),
            Point2::new(h, h),
            Point2::new(-h, h),
        ]],
        centroid: o,
        area: side * side,
        extent: [[-h, h], [-h, h]],
        zone: None,
        zone_kind: None,
    }
}

/// A report over `surfaces`, surface `k` with verdict `status(k)`.
fn report_of(surfaces: &[Surface], status: impl Fn(usize) -> Status) -> Report {
    let design = Design::default();
    let mut r = sample_report();
    r.surfaces = (surfaces.iter().enumerate())
        .map(|(k, s)| {
            let mut rep = design_surface_report(&design, s);
            rep.status = status(k);
            rep
        })
        .collect();
    r
}

/// The labels the plan places for `surfaces` judged by `status`.
fn plan_labels(surfaces: &[Surface], status: impl Fn(usize) -> Status) -> Vec<Candidate> {
    let r = report_of(surfaces, status);
    let [plan, ..] = view_list();
    let lay = layout(&plan, surfaces).expect("the slabs face the plan");
    view_labels(&plan, &r, &lay)
}

/// A 20 x 20 grid of 1 m slabs 0.2 m apart: each label fits its slab, most collide.
fn crowd() -> Vec<Surface> {
    (0..400)
        .map(|k| {
            let c = [(k % 20) as f64 * 0.2, (k / 20) as f64 * 0.2];
            slab(&format!("e{k}:{}", k % 7), c, 0.01 * (k % 5) as f64, 1.0)
        })
        .collect()
}

fn crowd_status(k: usize) -> Status {
    match k % 11 {
        0 => Status::OutOfLimits,
        5 => Status::Undecidable,
        _ => Status::Ok,
    }
}

#[test]
fn crowded_labels_never_overlap_and_every_surface_keeps_its_title() {
    let surfaces = crowd();
    let placed = plan_labels(&surfaces, crowd_status);
    assert!(
        placed.len() > 1 && placed.len() < surfaces.len(),
        "{} placed",
        placed.len()
    );
    for (k, a) in placed.iter().enumerate() {
        for b in &placed[k + 1..] {
            assert!(
                !a.text.overlaps(&b.text),
                "{} and {} overlap",
                a.surface,
                b.surface
            );
        }
    }
    let page = crate::report::html::render(&report_of(&surfaces, crowd_status), &surfaces, &[]);
    let plan = (page.split("<figure>").nth(1))
        .and_then(|f| f.split("</figure>").next())
        .expect("the plan comes first");
    assert_eq!(plan.matches("<title>").count(), surfaces.len());
    assert_eq!(plan.matches("<text ").count(), placed.len());
}

#[test]
fn out_of_limits_takes_the_spot_before_a_larger_ok_surface() {
    // Both fit on their own; the ok one is bigger and comes first in the design.
    let surfaces = [
        slab("big:0", [0.0, 0.0], 0.0, 3.0),
        slab("bad:0", [0.0, 0.0], 0.1, 2.0),
    ];
    let alone = plan_labels(&surfaces[..1], |_| Status::Ok);
    assert_eq!(alone.len(), 1);
    let placed = plan_labels(&surfaces, |k| [Status::Ok, Status::OutOfLimits][k]);
    assert_eq!(placed.iter().map(|c| c.surface).collect::<Vec<_>>(), [1]);
    let placed = plan_labels(&surfaces, |k| [Status::Ok, Status::Undecidable][k]);
    assert_eq!(placed.iter().map(|c| c.surface).collect::<Vec<_>>(), [1]);
}

#[test]
fn one_big_surface_gets_its_label_at_full_size() {
    let surfaces = [slab("s1:0", [2.0, 1.5], 3.0, 4.0)];
    let r = report_of(&surfaces, |_| Status::Ok);
    let [plan, ..] = view_list();
    let lay = layout(&plan, &surfaces).expect("the slab faces the plan");
    let placed = view_labels(&plan, &r, &lay);
    assert_eq!(placed.len(), 1);
    assert_eq!(placed[0].font, lay.font);
    let page = crate::report::html::render(&r, &surfaces, &[]);
    assert!(page.contains(">s1:0</text>"));
}

#[test]
fn a_wall_drawn_upright_in_the_plan_is_labelled_along_it() {
    let (r, surfaces) = (sample_report(), sample_surfaces());
    let [plan, ..] = view_list();
    let lay = layout(&plan, &surfaces).expect("the sample faces the plan");
    let placed = view_labels(&plan, &r, &lay);
    let east = placed
        .iter()
        .find(|c| r.surfaces[c.surface].design.id == "w2:0")
        .expect("w2:0 labelled in the plan");
    assert!(east.vertical);
    assert!(east.text.y1 - east.text.y0 > east.text.x1 - east.text.x0);
}

#[test]
fn the_same_input_gives_the_same_page() {
    let surfaces = crowd();
    let r = report_of(&surfaces, crowd_status);
    let page = crate::report::html::render(&r, &surfaces, &[0.001]);
    assert_eq!(page, crate::report::html::render(&r, &surfaces, &[0.001]));
}
