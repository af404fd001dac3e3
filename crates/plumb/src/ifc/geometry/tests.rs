//! Placements, extrusions, profiles, arcs, mapped items, breps and half-space clips.

use super::*;
use crate::ifc::step::parse_step;
use std::f64::consts::PI;
use std::path::Path;

fn file(data: &str) -> StepFile {
    let t = format!(
        "ISO-10303-21;HEADER;FILE_DESCRIPTION((''),'2;1');FILE_NAME('','',(''),(''),'','','');FILE_SCHEMA(('IFC4'));ENDSEC;DATA;\n{data}\nENDSEC;END-ISO-10303-21;"
    );
    parse_step(t.as_bytes(), Path::new("t.ifc")).unwrap()
}

fn area(f: &Faces) -> f64 {
    f.iter().map(|p| crate::geom::polygon_area(p)).sum()
}

#[test]
fn placement_chain_composes() {
    let f = file(
        "#1=IFCCARTESIANPOINT((10.,0.,0.));#2=IFCDIRECTION((0.,0.,1.));#3=IFCDIRECTION((0.,1.,0.));\
         #4=IFCAXIS2PLACEMENT3D(#1,#2,#3);#5=IFCLOCALPLACEMENT($,#4);\
         #6=IFCCARTESIANPOINT((1.,2.,3.));#7=IFCAXIS2PLACEMENT3D(#6,$,$);#8=IFCLOCALPLACEMENT(#5,#7);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let x = g.object_placement(&Value::Ref(8)).unwrap();
    // Parent rotated 90° about Z: local (1,2,3) -> (-2,1,3), then moved by (10,0,0).
    let p = apply(&x, &Point3::origin());
    assert!((p - Point3::new(8.0, 1.0, 3.0)).norm() < 1e-12, "{p}");
}

#[test]
fn rectangle_extrusion_area_and_box() {
    let f = file(
        "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);\
         #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,4.,0.2);#4=IFCCARTESIANPOINT((0.,0.,0.));\
         #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
         #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,3.);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let faces = g.item(&Value::Ref(7)).unwrap();
    assert_eq!(faces.len(), 6);
    let want = 2.0 * (4.0 * 0.2 + 4.0 * 3.0 + 0.2 * 3.0);
    assert!((area(&faces) - want).abs() < 1e-9);
    let bb = crate::geom::Aabb::from_points(faces.iter().flatten());
    assert!((bb.min - Point3::new(-2.0, -0.1, 0.0)).norm() < 1e-12);
    assert!((bb.max - Point3::new(2.0, 0.1, 3.0)).norm() < 1e-12);
    // Outward: the top face's normal points up.
    let top = faces
        .iter()
        .find(|f| f.iter().all(|p| (p.z - 3.0).abs() < 1e-12))
        .unwrap();
    assert!(crate::geom::newell_normal(top).z > 0.0);
}

#[test]
fn profile_with_void_and_circle_tolerance() {
    let f = file(
        "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCCARTESIANPOINT((2.,0.));#3=IFCCARTESIANPOINT((2.,2.));\
         #4=IFCCARTESIANPOINT((0.,2.));#5=IFCPOLYLINE((#1,#2,#3,#4,#1));\
         #6=IFCCARTESIANPOINTLIST2D(((0.5,0.5),(1.5,0.5),(1.5,1.5),(0.5,1.5)));\
         #7=IFCINDEXEDPOLYCURVE(#6,(IFCLINEINDEX((1,2,3,4,1))),$);\
         #8=IFCARBITRARYPROFILEDEFWITHVOIDS(.AREA.,$,#5,(#7));\
         #9=IFCCARTESIANPOINT((0.,0.,0.));#10=IFCAXIS2PLACEMENT3D(#9,$,$);#11=IFCDIRECTION((0.,0.,1.));\
         #12=IFCEXTRUDEDAREASOLID(#8,#10,#11,1.);\
         #13=IFCCIRCLEPROFILEDEF(.AREA.,$,$,0.5);#14=IFCEXTRUDEDAREASOLID(#13,#10,#11,1.);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let faces = g.item(&Value::Ref(12)).unwrap();
    // Caps 2 x (4 - 1), outer sides 8, hole sides 4.
    assert!(
        (area(&faces) - (6.0 + 8.0 + 4.0)).abs() < 1e-9,
        "{}",
        area(&faces)
    );
    let cyl = g.item(&Value::Ref(14)).unwrap();
    let exact = 2.0 * PI * 0.25 + 2.0 * PI * 0.5;
    let rel = (area(&cyl) - exact).abs() / exact;
    assert!(rel < 0.002, "{rel}");
    // Every vertex on the circle, chord sagitta within tolerance.
    let n = cyl.len() - 2;
    let sag = 0.5 * (1.0 - (PI / n as f64).cos());
    assert!(sag <= CHORD_TOL_M + 1e-12, "{sag}");
}

#[test]
fn trimmed_arc_in_degrees_and_composite() {
    let f = file(
        "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);#3=IFCCIRCLE(#2,1.);\
         #4=IFCTRIMMEDCURVE(#3,(IFCPARAMETERVALUE(0.)),(IFCPARAMETERVALUE(90.)),.T.,.PARAMETER.);",
    );
    let g = Geo::new(&f, 1.0, PI / 180.0);
    let p = g.curve(&Value::Ref(4)).unwrap();
    assert!((p[0] - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    assert!((p.last().unwrap() - Point3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    assert!(p.iter().all(|q| (q.coords.norm() - 1.0).abs() < 1e-12));
}

#[test]
fn mapped_item_with_scale_and_faceted_brep() {
    let f = file(
        "#1=IFCCARTESIANPOINT((0.,0.,0.));#2=IFCCARTESIANPOINT((1.,0.,0.));#3=IFCCARTESIANPOINT((0.,1.,0.));\
         #4=IFCPOLYLOOP((#1,#2,#3));#5=IFCFACEOUTERBOUND(#4,.T.);#6=IFCFACE((#5));\
         #7=IFCCLOSEDSHELL((#6));#8=IFCFACETEDBREP(#7);\
         #9=IFCAXIS2PLACEMENT3D(#1,$,$);#10=IFCSHAPEREPRESENTATION($,'Body','Brep',(#8));\
         #11=IFCREPRESENTATIONMAP(#9,#10);#12=IFCCARTESIANPOINT((5.,0.,0.));\
         #13=IFCCARTESIANTRANSFORMATIONOPERATOR3D($,$,#12,2.,$);#14=IFCMAPPEDITEM(#11,#13);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let faces = g.item(&Value::Ref(14)).unwrap();
    assert_eq!(faces.len(), 1);
    assert!((area(&faces) - 2.0).abs() < 1e-12);
    assert!((faces[0][1] - Point3::new(7.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn half_space_clip_cuts_a_box() {
    // A 1 m cube clipped by the plane z = 0.5 (normal up, material below: flag .F. keeps
    // what lies below? No: DIFFERENCE removes the half-space's material).
    let f = file(
        "#1=IFCCARTESIANPOINT((0.,0.));#2=IFCAXIS2PLACEMENT2D(#1,$);\
         #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,1.,1.);#4=IFCCARTESIANPOINT((0.,0.,0.));\
         #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
         #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,1.);#8=IFCCARTESIANPOINT((0.,0.,0.5));\
         #9=IFCAXIS2PLACEMENT3D(#8,$,$);#10=IFCPLANE(#9);#11=IFCHALFSPACESOLID(#10,.F.);\
         #12=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#7,#11);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let faces = g.item(&Value::Ref(12)).unwrap();
    // Flag .F.: the material is on the normal's side (above), so the lower half remains.
    let bb = crate::geom::Aabb::from_points(faces.iter().flatten());
    assert!(
        (bb.max.z - 0.5).abs() < 1e-9 && bb.min.z.abs() < 1e-9,
        "{bb:?}"
    );
    assert!(
        (area(&faces) - (1.0 + 1.0 + 4.0 * 0.5)).abs() < 1e-9,
        "{}",
        area(&faces)
    );
}

#[test]
fn face_sets_with_and_without_pn_index() {
    let f = file(
        "#1=IFCCARTESIANPOINTLIST3D(((0.,0.,0.),(1.,0.,0.),(1.,1.,0.),(0.,1.,0.),(9.,9.,9.)));\
         #2=IFCTRIANGULATEDFACESET(#1,$,.F.,((1,2,3),(1,3,4)),$);\
         #3=IFCINDEXEDPOLYGONALFACE((1,2,3,4));#4=IFCPOLYGONALFACESET(#1,.F.,(#3),(1,2,3,4,5));\
         #5=IFCTRIANGULATEDFACESET(#1,$,.F.,((1,2,9)),$);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    assert!((area(&g.item(&Value::Ref(2)).unwrap()) - 1.0).abs() < 1e-12);
    assert!((area(&g.item(&Value::Ref(4)).unwrap()) - 1.0).abs() < 1e-12);
    let e = g.item(&Value::Ref(5)).unwrap_err();
    assert!(e.contains("#5") && e.contains("out of range"), "{e}");
}

#[test]
fn polygonal_bounded_half_space_cuts_only_inside_its_boundary() {
    // A 4 x 1 x 1 box; the bounded half-space removes z > 0.5 only where 0 <= x <= 2.
    let f = file(
        "#1=IFCCARTESIANPOINT((2.,0.5));#2=IFCAXIS2PLACEMENT2D(#1,$);\
         #3=IFCRECTANGLEPROFILEDEF(.AREA.,$,#2,4.,1.);#4=IFCCARTESIANPOINT((0.,0.,0.));\
         #5=IFCAXIS2PLACEMENT3D(#4,$,$);#6=IFCDIRECTION((0.,0.,1.));\
         #7=IFCEXTRUDEDAREASOLID(#3,#5,#6,1.);#8=IFCCARTESIANPOINT((0.,0.,0.5));\
         #9=IFCAXIS2PLACEMENT3D(#8,$,$);#10=IFCPLANE(#9);\
         #11=IFCCARTESIANPOINT((0.,-1.));#12=IFCCARTESIANPOINT((2.,-1.));#13=IFCCARTESIANPOINT((2.,2.));\
         #14=IFCCARTESIANPOINT((0.,2.));#15=IFCPOLYLINE((#11,#12,#13,#14,#11));\
         #16=IFCPOLYGONALBOUNDEDHALFSPACE(#10,.F.,#5,#15);\
         #17=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#7,#16);",
    );
    let g = Geo::new(&f, 1.0, 1.0);
    let faces = g.item(&Value::Ref(17)).unwrap();
    // Left half 2 x 1 x 0.5, right half 2 x 1 x 1 (an L in section).
    let want = 2.0 * (2.0 * 0.5 + 2.0 * 1.0) // front and back
        + 0.5 + 1.0 // end faces
        + 4.0 // bottom
        + 2.0 + 2.0 // the two tops
        + 0.5; // the step
    assert!(
        (area(&faces) - want).abs() < 1e-9,
        "{} vs {want}",
        area(&faces)
    );
}
