//! IFC design input: a STEP reader, the geometry subset real files use, and the semantics
//! (products with a body become elements, spaces become zones, storeys are kept).
//!
//! Any entity whose seventh parameter refers to an `IfcProductDefinitionShape` is a product
//! (this holds for every `IfcProduct` subtype in IFC2X3 and IFC4, so no schema tables are
//! needed). A product with a `Body` shape representation becomes one [`Element`]; spaces become
//! interior zones; openings (`IfcRelVoidsElement`) are cut out of their element. What cannot be
//! built is named in [`IfcModel::skipped`], never dropped silently.

pub mod csg;
pub mod geometry;
mod loops;
pub mod step;
pub mod zones;

use crate::design::{Design, Element, Zone, ZoneKind};
use crate::error::{Error, Result};
use crate::geom::{Aabb, Point3};
use crate::mesh::{Face, Mesh};
use geometry::{transform_faces, Faces, Geo};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use step::{Entity, StepFile, Value};

/// Classes with a body that are not building elements: voids, rooms, helpers.
const NOT_ELEMENTS: [&str; 6] = [
    "IFCOPENINGELEMENT",
    "IFCOPENINGSTANDARDCASE",
    "IFCSPACE",
    "IFCVIRTUALELEMENT",
    "IFCANNOTATION",
    "IFCGRID",
];

/// Something plumb could not build: the entity and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    /// The product the entity belongs to (`#12=IFCWALL`), or the entity itself.
    pub product: String,
    /// Why, naming the entity that failed (`#345=IFCSWEPTDISKSOLID: unsupported ...`).
    pub reason: String,
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.product, self.reason)
    }
}

/// An IFC file read as a design.
#[derive(Debug, Clone, Default)]
pub struct IfcModel {
    /// The schema named in the header (`IFC2X3`, `IFC4`, ...).
    pub schema: String,
    /// Metres per file length unit.
    pub length_scale: f64,
    /// One element per product with a body, in file order; metres, file coordinates.
    pub design: Design,
    /// `IsExternal` of each element (same order), from its `Pset_*Common`.
    pub is_external: Vec<Option<bool>>,
    /// `IfcSpace`s with a body, as interior zones with closed meshes.
    pub spaces: Vec<Zone>,
    /// Storey names in file order.
    pub storeys: Vec<String>,
    /// Items, openings and products that could not be built.
    pub skipped: Vec<Skipped>,
}

/// Reads an IFC file (STEP physical file) into elements, spaces and storeys.
pub fn read_ifc(path: &Path) -> Result<IfcModel> {
    let f = step::read_step(path)?;
    model_from_step(&f, path)
}

/// Builds the model from a parsed file; `path` names the file in errors.
pub fn model_from_step(f: &StepFile, path: &Path) -> Result<IfcModel> {
    let schema = f.header.schemas.first().cloned().unwrap_or_default();
    let (length_scale, angle_scale) = units(f);
    let g = Geo::new(f, length_scale, angle_scale);
    let prec = precision_m(f, length_scale);
    let mut m = IfcModel {
        schema,
        length_scale,
        ..Default::default()
    };
    skip_dangling(f, &mut m.skipped);
    let elements = build_products(f, &g, prec, &mut m);
    if elements.is_empty() {
        let why = if m.skipped.is_empty() {
            "the IFC file has no products with a Body representation".to_string()
        } else {
            format!(
                "no product with a Body representation could be built ({} skipped, first: {})",
                m.skipped.len(),
                m.skipped[0]
            )
        };
        return Err(Error::unusable(path, why));
    }
    for (el, ext) in elements {
        m.design.elements.push(el);
        m.is_external.push(ext);
    }
    Ok(m)
}

/// Records every reference to an undefined instance as skipped.
fn skip_dangling(f: &StepFile, skipped: &mut Vec<Skipped>) {
    for (id, r) in &f.dangling {
        let class = f.get(*id).map(|e| e.class.as_str()).unwrap_or("?");
        skipped.push(Skipped {
            product: format!("#{id}={class}"),
            reason: format!("refers to undefined instance #{r}; the reference is read as unset"),
        });
    }
}

/// Builds every product with a body: spaces become zones of `m`, the rest elements (with
/// their `IsExternal`, names made unique); storeys and what was skipped go into `m` too.
fn build_products(
    f: &StepFile,
    g: &Geo,
    prec: f64,
    m: &mut IfcModel,
) -> Vec<(Element, Option<bool>)> {
    let length_scale = m.length_scale;
    let storey_of = storeys(f, &mut m.storeys);
    let external = is_external(f);
    let openings = openings(f);
    let mut names: Vec<(String, u32)> = Vec::new();
    let mut elements: Vec<(Element, Option<bool>)> = Vec::new();
    for e in &f.entities {
        let Some(shape) = product_shape(f, e) else {
            continue;
        };
        let Some(body) = body_items(f, shape) else {
            continue;
        };
        let label = format!("#{}={}", e.id, e.class);
        if matches!(
            e.class.as_str(),
            "IFCOPENINGELEMENT" | "IFCOPENINGSTANDARDCASE"
        ) {
            continue;
        }
        let mut faces = match product_faces(g, e, &body, &label, &mut m.skipped) {
            Some(x) => x,
            None => continue,
        };
        if e.class == "IFCSPACE" {
            m.spaces.extend(space_zone(e, &faces, length_scale, prec));
            continue;
        }
        if NOT_ELEMENTS.contains(&e.class.as_str()) {
            continue;
        }
        for o in openings.get(&e.id).into_iter().flatten() {
            cut_opening(g, *o, &mut faces, &label, &mut m.skipped);
        }
        let guid = text(e, 0);
        let name = text(e, 2)
            .or_else(|| guid.clone())
            .unwrap_or_else(|| label.clone());
        let mesh = to_mesh(&faces, length_scale, prec, &name);
        if mesh.faces.is_empty() {
            m.skipped.push(Skipped {
                product: label,
                reason: "the body has no faces with area".into(),
            });
            continue;
        }
        names.push((name.clone(), e.id));
        elements.push((
            Element {
                name,
                mesh,
                ifc_guid: guid,
                ifc_class: Some(class_name(&e.class)),
                storey: storey_of.get(&e.id).cloned(),
            },
            external.get(&e.id).copied(),
        ));
    }
    unique_names(&mut elements, &names);
    elements
}

/// An `IfcSpace`'s body as an interior zone; `None` when none of its faces has area.
fn space_zone(e: &Entity, faces: &Faces, length_scale: f64, prec: f64) -> Option<Zone> {
    let name = text(e, 2)
        .or_else(|| text(e, 7))
        .unwrap_or_else(|| format!("space #{}", e.id));
    let mesh = to_mesh(faces, length_scale, prec, &name);
    (!mesh.faces.is_empty()).then_some(Zone {
        name,
        kind: ZoneKind::Interior,
        mesh: Some(mesh),
    })
}

/// The product's `IfcProductDefinitionShape`, when `e` is a product.
fn product_shape<'a>(f: &'a StepFile, e: &Entity) -> Option<&'a Entity> {
    let r = e.args.get(6)?.as_ref_id()?;
    let s = f.get(r)?;
    (s.class == "IFCPRODUCTDEFINITIONSHAPE").then_some(s)
}

/// The items of the shape's `Body` representation(s).
fn body_items(f: &StepFile, shape: &Entity) -> Option<Vec<Value>> {
    let mut items = Vec::new();
    let mut found = false;
    for r in shape.arg(2).as_list()? {
        let Some(rep) = r.as_ref_id().and_then(|id| f.get(id)) else {
            continue;
        };
        if rep
            .arg(1)
            .as_str()
            .is_some_and(|s| s.eq_ignore_ascii_case("body"))
        {
            found = true;
            items.extend(rep.arg(3).as_list().unwrap_or(&[]).iter().cloned());
        }
    }
    found.then_some(items)
}

/// The product's body in world coordinates (file units); `None` (with skips recorded) when
/// nothing could be built.
fn product_faces(
    g: &Geo,
    e: &Entity,
    items: &[Value],
    label: &str,
    skipped: &mut Vec<Skipped>,
) -> Option<Faces> {
    let place = match g.object_placement(e.arg(5)) {
        Ok(x) => x,
        Err(why) => {
            skipped.push(Skipped {
                product: label.into(),
                reason: format!("placement: {why}"),
            });
            return None;
        }
    };
    let mut faces = Faces::new();
    let mut any = false;
    for it in items {
        match g.item(it) {
            Ok(mut fs) => {
                transform_faces(&place, &mut fs);
                faces.extend(fs);
                any = true;
            }
            Err(why) => skipped.push(Skipped {
                product: label.into(),
                reason: why,
            }),
        }
    }
    if !any {
        if items.is_empty() {
            skipped.push(Skipped {
                product: label.into(),
                reason: "the Body representation has no items".into(),
            });
        }
        return None;
    }
    Some(faces)
}

/// Cuts one opening element out of `faces` (world, file units); what cannot be cut is skipped.
fn cut_opening(g: &Geo, opening: u32, faces: &mut Faces, label: &str, skipped: &mut Vec<Skipped>) {
    let Some(o) = g.f.get(opening) else { return };
    let olabel = format!("#{}={}", o.id, o.class);
    let Some(items) = product_shape(g.f, o).and_then(|s| body_items(g.f, s)) else {
        return;
    };
    let place = match g.object_placement(o.arg(5)) {
        Ok(x) => x,
        Err(why) => {
            skipped.push(Skipped {
                product: label.into(),
                reason: format!("opening {olabel} placement: {why}"),
            });
            return;
        }
    };
    for it in &items {
        let mut fs = match g.item(it) {
            Ok(fs) => fs,
            Err(why) => {
                skipped.push(Skipped {
                    product: label.into(),
                    reason: format!("opening {olabel}: {why}"),
                });
                continue;
            }
        };
        transform_faces(&place, &mut fs);
        match csg::Convex::from_faces(&fs) {
            Some(c) => *faces = csg::subtract(faces, &c),
            None => skipped.push(Skipped {
                product: label.into(),
                reason: format!("opening {olabel}: its body is not convex; not cut"),
            }),
        }
    }
}

/// The model context's precision in metres (points closer than this are one point), kept
/// between 0.1 um and 0.1 mm; 0.01 mm when the file states none.
fn precision_m(f: &StepFile, length_scale: f64) -> f64 {
    f.of_class("IFCGEOMETRICREPRESENTATIONCONTEXT")
        .find_map(|c| c.arg(3).as_f64())
        .map(|p| (p * length_scale).clamp(1e-7, 1e-4))
        .unwrap_or(1e-5)
}

/// Welds the faces' vertices (exactly equal after scaling) into one mesh group, cleans each
/// loop at the file's precision `prec` (metres; see `loops`), and drops faces without area.
fn to_mesh(faces: &Faces, scale: f64, prec: f64, name: &str) -> Mesh {
    let mut mesh = Mesh {
        groups: vec![name.to_string()],
        ..Default::default()
    };
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    for f in faces {
        let pts: Vec<Point3<f64>> = f.iter().map(|p| Point3::from(p.coords * scale)).collect();
        if pts.len() < 3
            || crate::geom::polygon_area(&pts) < 1e-10
            || pts.iter().any(|p| !p.coords.iter().all(|x| x.is_finite()))
        {
            continue;
        }
        let mut verts: Vec<u32> = Vec::with_capacity(pts.len());
        for p in pts {
            // Welding at 1e-7 m: shared corners written by different faces agree to that.
            let key = [p.x, p.y, p.z].map(|x| ((x * 1e7).round() as i64) as u64);
            let next = mesh.positions.len() as u32;
            let v = *index.entry(key).or_insert_with(|| {
                mesh.positions.push(p);
                next
            });
            verts.push(v);
        }
        let verts = loops::clean_loop(&mesh.positions, verts, prec);
        if verts.len() < 3 {
            continue;
        }
        let face = Face {
            vertices: verts,
            group: 0,
        };
        if is_planar(&mesh, &face) {
            mesh.faces.push(face);
        } else {
            // A warped loop (terrain, road surfaces): its triangles, whose area is the loop's.
            for t in crate::mesh::triangulate_face(&mesh, &face) {
                mesh.faces.push(Face {
                    vertices: t.to_vec(),
                    group: 0,
                });
            }
        }
    }
    mesh
}

/// Whether every vertex lies within 0.1 mm of the face's Newell plane.
fn is_planar(mesh: &Mesh, f: &Face) -> bool {
    if f.vertices.len() <= 3 {
        return true;
    }
    let pts = mesh.face_points(f);
    let n = crate::geom::newell_normal(&pts);
    let len = n.norm();
    if len < 1e-15 {
        return true;
    }
    let n = n / len;
    let c = pts
        .iter()
        .map(|p| p.coords)
        .sum::<crate::geom::Vector3<f64>>()
        / pts.len() as f64;
    pts.iter().all(|p| (p.coords - c).dot(&n).abs() <= 1e-4)
}

fn text(e: &Entity, i: usize) -> Option<String> {
    e.arg(i)
        .as_str()
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::to_string)
}

/// `IFCWALLSTANDARDCASE` -> `IfcWallStandardCase` for the classes buildings use.
pub fn class_name(upper: &str) -> String {
    const KNOWN: &[&str] = &[
        "IfcWallStandardCase",
        "IfcWallElementedCase",
        "IfcWall",
        "IfcSlabStandardCase",
        "IfcSlab",
        "IfcBeamStandardCase",
        "IfcBeam",
        "IfcColumnStandardCase",
        "IfcColumn",
        "IfcWindowStandardCase",
        "IfcWindow",
        "IfcDoorStandardCase",
        "IfcDoor",
        "IfcRoof",
        "IfcStairFlight",
        "IfcStair",
        "IfcRampFlight",
        "IfcRamp",
        "IfcRailing",
        "IfcMember",
        "IfcPlate",
        "IfcCovering",
        "IfcFooting",
        "IfcPile",
        "IfcCurtainWall",
        "IfcBuildingElementProxy",
        "IfcFurnishingElement",
        "IfcFurniture",
        "IfcFlowTerminal",
        "IfcFlowSegment",
        "IfcFlowFitting",
        "IfcSite",
        "IfcBuilding",
        "IfcBuildingStorey",
        "IfcSpace",
        "IfcOpeningElement",
        "IfcChimney",
        "IfcShadingDevice",
        "IfcElementAssembly",
        "IfcGeographicElement",
        "IfcCivilElement",
        "IfcTransportElement",
        "IfcDistributionElement",
        "IfcBuildingElementPart",
        "IfcReinforcingBar",
    ];
    KNOWN
        .iter()
        .find(|k| k.eq_ignore_ascii_case(upper))
        .map(|k| k.to_string())
        .unwrap_or_else(|| {
            let lower = upper.to_ascii_lowercase();
            let mut s = String::from("Ifc");
            s.push_str(lower.get(3..).unwrap_or(""));
            s
        })
}

/// Metres per length unit and radians per plane-angle unit, from the project's unit assignment.
pub fn units(f: &StepFile) -> (f64, f64) {
    let mut length = 1.0;
    let mut angle = 1.0;
    let Some(ua) = f.of_class("IFCUNITASSIGNMENT").next() else {
        return (length, angle);
    };
    for u in ua.arg(0).as_list().unwrap_or(&[]) {
        let Some(e) = u.as_ref_id().and_then(|id| f.get(id)) else {
            continue;
        };
        let Some(kind) = e.arg(1).as_enum() else {
            continue;
        };
        let Some(s) = unit_scale(f, e, 0) else {
            continue;
        };
        match kind {
            "LENGTHUNIT" => length = s,
            "PLANEANGLEUNIT" => angle = s,
            _ => {}
        }
    }
    (length, angle)
}

fn unit_scale(f: &StepFile, e: &Entity, depth: usize) -> Option<f64> {
    if depth > 8 {
        return None;
    }
    match e.class.as_str() {
        "IFCSIUNIT" => {
            let prefix = match e.arg(2).as_enum() {
                None => 1.0,
                Some(p) => si_prefix(p)?,
            };
            Some(prefix)
        }
        "IFCCONVERSIONBASEDUNIT" | "IFCCONVERSIONBASEDUNITWITHOFFSET" => {
            let m = f.get(e.arg(3).as_ref_id()?)?;
            let v = m.arg(0).as_f64()?;
            let base = f.get(m.arg(1).as_ref_id()?)?;
            Some(v * unit_scale(f, base, depth + 1)?)
        }
        _ => None,
    }
}

fn si_prefix(p: &str) -> Option<f64> {
    Some(match p {
        "EXA" => 1e18,
        "PETA" => 1e15,
        "TERA" => 1e12,
        "GIGA" => 1e9,
        "MEGA" => 1e6,
        "KILO" => 1e3,
        "HECTO" => 1e2,
        "DECA" => 1e1,
        "DECI" => 1e-1,
        "CENTI" => 1e-2,
        "MILLI" => 1e-3,
        "MICRO" => 1e-6,
        "NANO" => 1e-9,
        _ => return None,
    })
}

/// Storey name of every product contained in (or aggregated under something contained in) a
/// storey; fills `names` with the storeys in file order.
fn storeys(f: &StepFile, names: &mut Vec<String>) -> HashMap<u32, String> {
    let mut storey_name: HashMap<u32, String> = HashMap::new();
    for s in f.of_class("IFCBUILDINGSTOREY") {
        let n = text(s, 2).unwrap_or_else(|| format!("storey #{}", s.id));
        names.push(n.clone());
        storey_name.insert(s.id, n);
    }
    let mut out: HashMap<u32, String> = HashMap::new();
    for r in f.of_class("IFCRELCONTAINEDINSPATIALSTRUCTURE") {
        let Some(n) = r.arg(5).as_ref_id().and_then(|id| storey_name.get(&id)) else {
            continue;
        };
        for x in r.arg(4).as_list().unwrap_or(&[]) {
            if let Some(id) = x.as_ref_id() {
                out.insert(id, n.clone());
            }
        }
    }
    // Parts (stair flights, roof slabs, curtain-wall plates) inherit their whole's storey.
    let mut parent: HashMap<u32, u32> = HashMap::new();
    for r in f.of_class("IFCRELAGGREGATES") {
        let Some(whole) = r.arg(4).as_ref_id() else {
            continue;
        };
        for x in r.arg(5).as_list().unwrap_or(&[]) {
            if let Some(id) = x.as_ref_id() {
                parent.insert(id, whole);
            }
        }
    }
    let ids: Vec<u32> = parent.keys().copied().collect();
    for id in ids {
        let mut cur = id;
        for _ in 0..16 {
            if let Some(n) = out.get(&cur).cloned() {
                out.entry(id).or_insert(n);
                break;
            }
            match parent.get(&cur) {
                Some(&p) => cur = p,
                None => break,
            }
        }
    }
    out
}

/// `IsExternal` per product, from property sets named `Pset_*Common`.
fn is_external(f: &StepFile) -> HashMap<u32, bool> {
    let mut out = HashMap::new();
    for r in f.of_class("IFCRELDEFINESBYPROPERTIES") {
        let Some(ps) = r.arg(5).as_ref_id().and_then(|id| f.get(id)) else {
            continue;
        };
        if ps.class != "IFCPROPERTYSET" {
            continue;
        }
        let name = ps.arg(2).as_str().unwrap_or("");
        if !(name.starts_with("Pset_") && name.ends_with("Common")) {
            continue;
        }
        let value = ps.arg(4).as_list().unwrap_or(&[]).iter().find_map(|p| {
            let p = f.get(p.as_ref_id()?)?;
            (p.class == "IFCPROPERTYSINGLEVALUE" && p.arg(0).as_str() == Some("IsExternal"))
                .then(|| p.arg(2).as_enum().map(|v| v == "T"))
                .flatten()
        });
        if let Some(v) = value {
            for x in r.arg(4).as_list().unwrap_or(&[]) {
                if let Some(id) = x.as_ref_id() {
                    out.insert(id, v);
                }
            }
        }
    }
    out
}

/// Opening elements of each element, from `IfcRelVoidsElement`.
fn openings(f: &StepFile) -> HashMap<u32, Vec<u32>> {
    let mut out: HashMap<u32, Vec<u32>> = HashMap::new();
    for r in f.of_class("IFCRELVOIDSELEMENT") {
        if let (Some(el), Some(op)) = (r.arg(4).as_ref_id(), r.arg(5).as_ref_id()) {
            out.entry(el).or_default().push(op);
        }
    }
    out
}

/// Names are the surfaces' id prefix, so repeated names get the instance id appended.
fn unique_names(elements: &mut [(Element, Option<bool>)], names: &[(String, u32)]) {
    let mut count: HashMap<&str, usize> = HashMap::new();
    for (n, _) in names {
        *count.entry(n.as_str()).or_insert(0) += 1;
    }
    let dup: HashSet<String> = count
        .into_iter()
        .filter(|(_, c)| *c > 1)
        .map(|(n, _)| n.to_string())
        .collect();
    for ((el, _), (n, id)) in elements.iter_mut().zip(names) {
        if dup.contains(n) {
            el.name = format!("{n}#{id}");
        }
    }
}

/// Bounding box of all elements, metres.
pub fn model_bbox(m: &IfcModel) -> Aabb {
    m.design
        .elements
        .iter()
        .map(Element::bbox)
        .filter(|b| !b.is_empty())
        .fold(
            Aabb::empty(),
            |a, b| if a.is_empty() { b } else { a.union(&b) },
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(data: &str) -> Result<IfcModel> {
        let t = format!(
            "ISO-10303-21;HEADER;FILE_DESCRIPTION((''),'2;1');FILE_NAME('','',(''),(''),'','','');FILE_SCHEMA(('IFC4'));ENDSEC;DATA;\n{data}\nENDSEC;END-ISO-10303-21;"
        );
        let f = step::parse_step(t.as_bytes(), Path::new("t.ifc"))?;
        model_from_step(&f, Path::new("t.ifc"))
    }

    const WALL_MM: &str = "#1=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);#2=IFCUNITASSIGNMENT((#1));\
        #3=IFCCARTESIANPOINT((0.,0.));#4=IFCAXIS2PLACEMENT2D(#3,$);\
        #5=IFCRECTANGLEPROFILEDEF(.AREA.,$,#4,4000.,200.);#6=IFCCARTESIANPOINT((2000.,100.,0.));\
        #7=IFCAXIS2PLACEMENT3D(#6,$,$);#8=IFCDIRECTION((0.,0.,1.));\
        #9=IFCEXTRUDEDAREASOLID(#5,#7,#8,3000.);#10=IFCSHAPEREPRESENTATION($,'Body','SweptSolid',(#9));\
        #11=IFCPRODUCTDEFINITIONSHAPE($,$,(#10));#12=IFCCARTESIANPOINT((0.,0.,0.));\
        #13=IFCAXIS2PLACEMENT3D(#12,$,$);#14=IFCLOCALPLACEMENT($,#13);\
        #15=IFCWALL('2O2Fr$t4X7Zf8NOew3FLOH',$,'W1',$,$,#14,#11,$,$);";

    #[test]
    fn millimetre_wall_in_metres_with_guid_and_class() {
        let m = model(WALL_MM).unwrap();
        assert!((m.length_scale - 0.001).abs() < 1e-15);
        assert_eq!(m.design.elements.len(), 1);
        let e = &m.design.elements[0];
        assert_eq!(e.name, "W1");
        assert_eq!(e.ifc_guid.as_deref(), Some("2O2Fr$t4X7Zf8NOew3FLOH"));
        assert_eq!(e.ifc_class.as_deref(), Some("IfcWall"));
        let b = e.bbox();
        assert!((b.max - Point3::new(4.0, 0.2, 3.0)).norm() < 1e-9, "{b:?}");
        assert!((e.raw_area() - 2.0 * (0.8 + 12.0 + 0.6)).abs() < 1e-9);
    }

    #[test]
    fn brep_loop_spike_and_backward_lobe_are_not_surface() {
        // One face: the unit square in x-z, its bottom edge carrying a 2 um wide spike 0.3 m
        // down at x = 0.2 and a clockwise lobe below x = 0.5; the context precision is 10 um.
        let pts = [
            (0.0, 0.0),
            (0.2, 0.0),
            (0.200_001, -0.3),
            (0.200_002, 0.0),
            (0.5, 0.0),
            (0.6, -0.3),
            (0.4, -0.3),
            (0.5, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
        ];
        let mut d = String::from(
            "#1=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,$,$);\
             #2=IFCCARTESIANPOINT((0.,0.,0.));#3=IFCAXIS2PLACEMENT3D(#2,$,$);\
             #4=IFCLOCALPLACEMENT($,#3);",
        );
        for (k, (x, z)) in pts.iter().enumerate() {
            d += &format!("#{}=IFCCARTESIANPOINT(({x:?},0.,{z:?}));", 100 + k);
        }
        let refs: Vec<String> = (0..pts.len()).map(|k| format!("#{}", 100 + k)).collect();
        d += &format!(
            "#10=IFCPOLYLOOP(({}));#11=IFCFACEOUTERBOUND(#10,.T.);#12=IFCFACE((#11));\
             #13=IFCCLOSEDSHELL((#12));#14=IFCFACETEDBREP(#13);\
             #15=IFCSHAPEREPRESENTATION(#1,'Body','Brep',(#14));\
             #16=IFCPRODUCTDEFINITIONSHAPE($,$,(#15));\
             #17=IFCBUILDINGELEMENTPROXY('0',$,'P',$,$,#4,#16,$,$);",
            refs.join(",")
        );
        let m = model(&d).unwrap();
        let e = &m.design.elements[0];
        let b = e.bbox();
        assert!(
            b.min.z.abs() < 1e-12 && (b.max.z - 1.0).abs() < 1e-12,
            "{b:?}"
        );
        assert!((e.raw_area() - 1.0).abs() < 1e-9, "{}", e.raw_area());
    }

    #[test]
    fn opening_is_cut_and_unsupported_items_are_named() {
        let data = format!(
            "{WALL_MM}#20=IFCRECTANGLEPROFILEDEF(.AREA.,$,#4,1000.,1000.);#21=IFCCARTESIANPOINT((1500.,-100.,1500.));\
             #22=IFCDIRECTION((0.,1.,0.));#23=IFCDIRECTION((1.,0.,0.));#24=IFCAXIS2PLACEMENT3D(#21,#22,#23);\
             #25=IFCEXTRUDEDAREASOLID(#20,#24,#8,400.);#26=IFCSHAPEREPRESENTATION($,'Body','SweptSolid',(#25));\
             #27=IFCPRODUCTDEFINITIONSHAPE($,$,(#26));#28=IFCOPENINGELEMENT('0',$,$,$,$,#14,#27,$,$);\
             #29=IFCRELVOIDSELEMENT('1',$,$,$,#15,#28);\
             #30=IFCSWEPTDISKSOLID(#9,1.,$,$,$);#31=IFCSHAPEREPRESENTATION($,'Body','X',(#30));\
             #32=IFCPRODUCTDEFINITIONSHAPE($,$,(#31));#33=IFCPIPESEGMENT('2',$,'P',$,$,#14,#32,$,$);"
        );
        let m = model(&data).unwrap();
        assert_eq!(m.design.elements.len(), 1);
        let a = m.design.elements[0].raw_area();
        let want = 2.0 * (0.8 + 12.0 + 0.6) - 2.0 + 4.0 * 0.2;
        assert!((a - want).abs() < 1e-6, "{a} vs {want}");
        assert_eq!(m.skipped.len(), 1);
        assert!(
            m.skipped[0].to_string().contains("#33=IFCPIPESEGMENT"),
            "{}",
            m.skipped[0]
        );
        assert!(
            m.skipped[0].to_string().contains("#30=IFCSWEPTDISKSOLID"),
            "{}",
            m.skipped[0]
        );
    }

    #[test]
    fn conversion_based_units() {
        let f = step::parse_step(
            b"ISO-10303-21;HEADER;FILE_DESCRIPTION((''),'2;1');FILE_NAME('','',(''),(''),'','','');FILE_SCHEMA(('IFC2X3'));ENDSEC;DATA;\n\
              #1=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);#2=IFCMEASUREWITHUNIT(IFCLENGTHMEASURE(0.3048),#1);\
              #3=IFCCONVERSIONBASEDUNIT(#9,.LENGTHUNIT.,'FOOT',#2);#4=IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.);\
              #5=IFCMEASUREWITHUNIT(IFCPLANEANGLEMEASURE(0.0174532925199433),#4);\
              #6=IFCCONVERSIONBASEDUNIT(#9,.PLANEANGLEUNIT.,'DEGREE',#5);#7=IFCUNITASSIGNMENT((#3,#6));\
              #9=IFCDIMENSIONALEXPONENTS(1,0,0,0,0,0,0);\nENDSEC;END-ISO-10303-21;",
            Path::new("t.ifc"),
        )
        .unwrap();
        let (l, a) = units(&f);
        assert!((l - 0.3048).abs() < 1e-15);
        assert!((a - std::f64::consts::PI / 180.0).abs() < 1e-12);
    }

    #[test]
    fn class_names_read_as_written_in_the_schema() {
        assert_eq!(class_name("IFCWALLSTANDARDCASE"), "IfcWallStandardCase");
        assert_eq!(
            class_name("IFCBUILDINGELEMENTPROXY"),
            "IfcBuildingElementProxy"
        );
        assert_eq!(class_name("IFCFOO"), "Ifcfoo");
    }
}
