//! `issues.bcfzip`: BCF 2.1, one topic per element with an out-of-limits surface, so that a BIM
//! coordinator sees the findings in the design tool. Each topic has a viewpoint per offending
//! surface (a perspective camera in front of it) and selects the element by IFC GUID when the
//! design is IFC. GUIDs derive from the element name and a hash of the report, so the same
//! check gives the same archive byte for byte.

use super::{Report, Status, SurfaceReport};
use std::fmt::Write as _;

/// Field of view of the viewpoints, degrees (BCF 2.1 allows 45-60).
const FOV_DEG: f64 = 60.0;

/// One BCF topic: an element and its out-of-limits surfaces.
#[derive(Debug, Clone)]
pub struct Topic<'a> {
    /// Deterministic topic GUID.
    pub guid: String,
    /// Element name.
    pub element: &'a str,
    /// The element's out-of-limits surfaces, report order.
    pub surfaces: Vec<&'a SurfaceReport>,
}

/// The topics of a report: elements with at least one `out_of_limits` surface, in report order.
pub fn topics(report: &Report) -> Vec<Topic<'_>> {
    let content = serde_json::to_vec(report).unwrap_or_default();
    let mut out: Vec<Topic<'_>> = Vec::new();
    for s in report
        .surfaces
        .iter()
        .filter(|s| s.status == Status::OutOfLimits)
    {
        let el = s.design.element.as_str();
        match out.iter_mut().find(|t| t.element == el) {
            Some(t) => t.surfaces.push(s),
            None => out.push(Topic {
                guid: uuid_from(&[b"topic", el.as_bytes(), &content]),
                element: el,
                surfaces: vec![s],
            }),
        }
    }
    out
}

/// A version-8 (name-based, custom hash) UUID from byte strings: two FNV-1a 64 hashes with
/// different offsets, so that it is stable across runs and platforms.
pub fn uuid_from(parts: &[&[u8]]) -> String {
    let fnv = |seed: u64| {
        let mut h = seed;
        for p in parts {
            for &b in p.iter().chain(&[0xFFu8]) {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01B3);
            }
        }
        h
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    let a = (a & !0xF000) | 0x8000; // version 8
    let b = (b & !(0xC << 60)) | (0x8 << 60); // RFC 4122 variant
    format!(
        "{:08x}-{:04x}-{:04x}-{:04x}-{:012x}",
        a >> 32,
        (a >> 16) & 0xFFFF,
        a & 0xFFFF,
        b >> 48,
        b & 0xFFFF_FFFF_FFFF
    )
}

/// Escapes text for XML content and attributes.
pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' && c != '\r' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// `bcf.version`.
pub fn version_xml() -> String {
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Version VersionId=\"2.1\">\n  <DetailedVersion>2.1</DetailedVersion>\n</Version>\n".to_string()
}

fn fmt_side(s: &SurfaceReport, k: usize) -> Option<String> {
    let axis = ["u", "v"][k];
    let built = s.built_dims_m?[k]?;
    let delta = s.delta_m?[k]?;
    let pct = s.delta_pct.and_then(|p| p[k]).unwrap_or(0.0);
    let limits = s
        .limits_m
        .as_ref()
        .map(|l| {
            l[k].iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(" and ")
        })
        .unwrap_or_default();
    let kind = s
        .side_kinds
        .map(|k2| format!(" {}", kind_name(k2[k])))
        .unwrap_or_default();
    Some(format!(
        "side {axis}{kind}: design {:.3} m, built {built:.3} m, delta {delta:+.3} m ({pct:+.2} %), limit {limits} m",
        s.design.design_dims_m[k]
    ))
}

/// The side kind's report word.
pub fn kind_name(k: crate::judge::SideKind) -> &'static str {
    use crate::judge::SideKind::*;
    match k {
        Plan => "plan",
        Elevation => "elevation",
        ClearPlan => "clear plan",
        ClearElevation => "clear elevation",
        Opening => "opening",
    }
}

/// The topic's description: one paragraph per surface with its deviations.
pub fn description(t: &Topic<'_>, rules: &str) -> String {
    let mut d = format!(
        "plumb: {} surface(s) of element {} out of limits ({rules} rules).",
        t.surfaces.len(),
        t.element
    );
    for s in &t.surfaces {
        let zone = s.design.zone.as_deref().unwrap_or("no zone");
        let _ = write!(
            d,
            "\n{} ({zone}), foul {}:",
            s.design.id,
            s.foul.unwrap_or(0)
        );
        for k in 0..2 {
            if let Some(line) = fmt_side(s, k) {
                let _ = write!(d, "\n  {line}");
            }
        }
        if let Some(f) = s.flatness.as_ref().filter(|f| f.verdict.is_some()) {
            let worst =
                f.at.iter()
                    .max_by(|a, b| a.deviation_m.total_cmp(&b.deviation_m));
            if let Some(a) = worst {
                let _ = write!(
                    d,
                    "\n  flatness: {:.1} mm over {:.2} m (limit {})",
                    a.deviation_m * 1000.0,
                    a.spacing_m,
                    a.limit_m
                        .map_or("-".into(), |l| format!("{:.1} mm", l * 1000.0))
                );
            }
        }
        if let Some(o) = s.offset_m {
            let _ = write!(d, "\n  plane offset {o:+.3} m");
        }
    }
    d
}

fn viewpoint_name(i: usize) -> String {
    if i == 0 {
        "viewpoint.bcfv".into()
    } else {
        format!("viewpoint-{}.bcfv", i + 1)
    }
}

/// `markup.bcf` of a topic.
pub fn markup_xml(t: &Topic<'_>, report: &Report, created: &str) -> String {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Markup>\n");
    let design_file = std::path::Path::new(&report.design.path)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let _ = writeln!(
        x,
        "  <Header>\n    <File isExternal=\"true\">\n      <Filename>{}</Filename>\n    </File>\n  </Header>",
        xml_escape(&design_file)
    );
    let _ = writeln!(
        x,
        "  <Topic Guid=\"{}\" TopicType=\"Issue\" TopicStatus=\"Open\">",
        t.guid
    );
    let _ = writeln!(
        x,
        "    <Title>{}</Title>",
        xml_escape(&format!(
            "{}: {} surface(s) out of limits",
            t.element,
            t.surfaces.len()
        ))
    );
    let mut labels = vec!["plumb".to_string(), "out_of_limits".to_string()];
    labels.push(format!("rules:{}", report.rules.name));
    for s in &t.surfaces {
        if let Some(k) = s.design.zone_kind {
            let l = format!("{k:?}").to_lowercase();
            if !labels.contains(&l) {
                labels.push(l);
            }
        }
    }
    if let Some(c) = t.surfaces.first().and_then(|s| s.design.ifc_class.clone()) {
        labels.push(c);
    }
    for l in &labels {
        let _ = writeln!(x, "    <Labels>{}</Labels>", xml_escape(l));
    }
    let _ = writeln!(x, "    <CreationDate>{created}</CreationDate>");
    x.push_str("    <CreationAuthor>plumb</CreationAuthor>\n");
    let _ = writeln!(
        x,
        "    <Description>{}</Description>",
        xml_escape(&description(t, &report.rules.name))
    );
    x.push_str("  </Topic>\n");
    for (i, s) in t.surfaces.iter().enumerate() {
        let _ = writeln!(
            x,
            "  <Viewpoints Guid=\"{}\">\n    <Viewpoint>{}</Viewpoint>\n    <Index>{i}</Index>\n  </Viewpoints>",
            viewpoint_guid(t, s),
            viewpoint_name(i)
        );
    }
    x.push_str("</Markup>\n");
    x
}

fn viewpoint_guid(t: &Topic<'_>, s: &SurfaceReport) -> String {
    uuid_from(&[b"viewpoint", t.guid.as_bytes(), s.design.id.as_bytes()])
}

/// A perspective camera in front of the surface, far enough back to see all of it, looking
/// along the inverted normal; up is world Z (or world Y for floors and ceilings).
pub fn camera(s: &SurfaceReport) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let n = s.design.normal;
    let c = s.design.centroid;
    let size = s.design.design_dims_m[0]
        .max(s.design.design_dims_m[1])
        .max(0.5);
    let half = (FOV_DEG.to_radians() / 2.0).tan();
    let dist = size * 0.6 / half + 0.5;
    let eye = [0, 1, 2].map(|i| c[i] + n[i] * dist);
    let dir = [-n[0], -n[1], -n[2]];
    let up = if n[2].abs() > 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    (eye, dir, up)
}

/// The viewpoint (`.bcfv`) of one surface of a topic.
pub fn viewpoint_xml(t: &Topic<'_>, s: &SurfaceReport) -> String {
    let (eye, dir, up) = camera(s);
    let xyz = |tag: &str, v: [f64; 3]| {
        format!(
            "    <{tag}>\n      <X>{:.6}</X>\n      <Y>{:.6}</Y>\n      <Z>{:.6}</Z>\n    </{tag}>\n",
            v[0], v[1], v[2]
        )
    };
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(x, "<VisualizationInfo Guid=\"{}\">", viewpoint_guid(t, s));
    x.push_str("  <Components>\n");
    if let Some(g) = s.design.ifc_guid.as_deref().filter(|g| is_ifc_guid(g)) {
        let _ = writeln!(
            x,
            "    <Selection>\n      <Component IfcGuid=\"{}\">\n        <OriginatingSystem>plumb</OriginatingSystem>\n        <AuthoringToolId>{}</AuthoringToolId>\n      </Component>\n    </Selection>",
            xml_escape(g),
            xml_escape(&s.design.id)
        );
    }
    x.push_str("    <Visibility DefaultVisibility=\"true\"/>\n  </Components>\n");
    x.push_str("  <PerspectiveCamera>\n");
    x.push_str(&xyz("CameraViewPoint", eye));
    x.push_str(&xyz("CameraDirection", dir));
    x.push_str(&xyz("CameraUpVector", up));
    let _ = writeln!(x, "    <FieldOfView>{FOV_DEG}</FieldOfView>");
    x.push_str("  </PerspectiveCamera>\n</VisualizationInfo>\n");
    x
}

/// True for a 22-character IFC GlobalId (the BCF `IfcGuid` type).
fn is_ifc_guid(g: &str) -> bool {
    g.len() == 22
        && g.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$')
}

/// All entries of the archive: `bcf.version`, then per topic its markup and viewpoints.
pub fn entries(report: &Report, created: &str) -> Vec<(String, Vec<u8>)> {
    let mut e = vec![("bcf.version".to_string(), version_xml().into_bytes())];
    for t in topics(report) {
        e.push((
            format!("{}/markup.bcf", t.guid),
            markup_xml(&t, report, created).into_bytes(),
        ));
        for (i, s) in t.surfaces.iter().enumerate() {
            e.push((
                format!("{}/{}", t.guid, viewpoint_name(i)),
                viewpoint_xml(&t, s).into_bytes(),
            ));
        }
    }
    e
}

/// Writes `issues.bcfzip`, atomically. `created` is the topics' xs:dateTime.
pub fn write_bcf(
    path: &std::path::Path,
    report: &Report,
    created: &str,
) -> crate::error::Result<()> {
    let bytes = super::zip::zip_stored(&entries(report, created))
        .map_err(|e| crate::error::Error::io(path, e))?;
    crate::write::atomic_write(path, |w| std::io::Write::write_all(w, &bytes))
}

/// An xs:dateTime (UTC) for seconds since the Unix epoch.
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::report::tests::sample_report;

    #[test]
    fn dates() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_797_169_599), "2026-12-13T13:46:39Z");
    }

    #[test]
    fn uuids_are_deterministic_and_well_formed() {
        let a = uuid_from(&[b"w3", b"content"]);
        assert_eq!(a, uuid_from(&[b"w3", b"content"]));
        assert_ne!(a, uuid_from(&[b"w3", b"content2"]));
        assert_ne!(a, uuid_from(&[b"w3c", b"ontent"]));
        let parts: Vec<&str> = a.split('-').collect();
        assert_eq!(
            parts.iter().map(|p| p.len()).collect::<Vec<_>>(),
            [8, 4, 4, 4, 12]
        );
        assert!(parts[2].starts_with('8'));
        assert!(a.chars().all(|c| c == '-' || c.is_ascii_hexdigit()));
    }

    #[test]
    fn one_topic_per_offending_element_with_deviations() {
        let r = sample_report();
        let t = topics(&r);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].element, "w1");
        assert_eq!(t[0].surfaces.len(), 1);
        let m = markup_xml(&t[0], &r, "2026-01-01T00:00:00Z");
        assert!(
            m.contains("<Title>w1: 1 surface(s) out of limits</Title>"),
            "{m}"
        );
        assert!(m.contains("delta +0.120 m (+2.18 %)"), "{m}");
        assert!(m.contains("<Labels>exterior</Labels>"), "{m}");
        assert!(m.contains("<Viewpoint>viewpoint.bcfv</Viewpoint>"));
        let v = viewpoint_xml(&t[0], t[0].surfaces[0]);
        assert!(v.contains("IfcGuid=\"2O2Fr$t4X7Zf8NOew3FLOH\""), "{v}");
        // The camera stands in front (normal -y) and looks back at the wall.
        let (eye, dir, up) = camera(t[0].surfaces[0]);
        assert!(
            eye[1] < -4.0 && dir == [0.0, 1.0, 0.0] && up == [0.0, 0.0, 1.0],
            "{eye:?}"
        );
        let e = entries(&r, "2026-01-01T00:00:00Z");
        let names: Vec<&str> = e.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names[0], "bcf.version");
        assert_eq!(names[1], format!("{}/markup.bcf", t[0].guid));
        assert_eq!(names[2], format!("{}/viewpoint.bcfv", t[0].guid));
        let z = super::super::zip::zip_stored(&e).unwrap();
        assert_eq!(super::super::zip::tests::read_stored(&z), e);
    }

    #[test]
    fn escapes() {
        assert_eq!(
            xml_escape("a<b & \"c\"\u{1}"),
            "a&lt;b &amp; &quot;c&quot; "
        );
    }
}
