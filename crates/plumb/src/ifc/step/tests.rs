//! Value kinds, references, escapes, comments, strict headers and the errors' line numbers.

use super::*;

fn wrap(data: &str) -> String {
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nFILE_NAME('a','b',(''),(''),'c','d','e');\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n{data}\nENDSEC;\nEND-ISO-10303-21;\n"
    )
}

fn parse(data: &str) -> Result<StepFile> {
    parse_step(wrap(data).as_bytes(), Path::new("t.ifc"))
}

#[test]
fn all_value_kinds() {
    let f =
        parse("#1=IFCX($,*,-12,1.5E-3,'s',.T.,#2,\"0FF\",(1,(2.,#2)),IFCLABEL('l'));\n#2=IFCY();")
            .unwrap();
    assert_eq!(f.header.schemas, vec!["IFC4".to_string()]);
    let e = f.get(1).unwrap();
    assert_eq!(e.class, "IFCX");
    assert_eq!(e.line, 8);
    assert_eq!(e.args[0], Value::Null);
    assert_eq!(e.args[1], Value::Derived);
    assert_eq!(e.args[2], Value::Int(-12));
    assert_eq!(e.args[3], Value::Real(0.0015));
    assert_eq!(e.args[4], Value::Str("s".into()));
    assert_eq!(e.args[5], Value::Enum("T".into()));
    assert_eq!(e.args[6], Value::Ref(2));
    assert_eq!(e.args[7], Value::Binary("0FF".into()));
    assert_eq!(
        e.args[8],
        Value::List(vec![
            Value::Int(1),
            Value::List(vec![Value::Real(2.0), Value::Ref(2)])
        ])
    );
    assert_eq!(e.args[9].as_str(), Some("l"));
    assert!(f.get(2).unwrap().args.is_empty());
}

#[test]
fn forward_reference_resolves() {
    let f = parse("#1=IFCA(#5);\n#5=IFCB(1);").unwrap();
    assert_eq!(f.get(1).unwrap().arg(0).as_ref_id(), Some(5));
    assert_eq!(f.get(5).unwrap().class, "IFCB");
}

#[test]
fn string_escapes() {
    let f = parse(
        r"#1=IFCA('it''s','a\\b','\S\D','\X\E4','\X2\00FC03A9\X0\','\X4\0001F600\X0\','W\X2\00E4\X0\nd');",
    )
    .unwrap();
    let s: Vec<&str> = f
        .get(1)
        .unwrap()
        .args
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert_eq!(s, vec!["it's", "a\\b", "Ä", "ä", "üΩ", "😀", "Wänd"]);
}

#[test]
fn page_escape_with_quote_character() {
    let f = parse(r"#1=IFCA('abc\S\'def');").unwrap();
    assert_eq!(f.get(1).unwrap().arg(0).as_str(), Some("abc§def"));
}

#[test]
fn errors_name_line_and_entity() {
    let e = parse("#1=IFCA(1);\n#2=IFCB(1,,2);")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 9, #2"), "{e}");
    assert!(e.contains("missing parameter"), "{e}");
    let e = parse("#1=IFCA(1);\n#1=IFCB(2);").unwrap_err().to_string();
    assert!(e.contains("line 9, #1") && e.contains("twice"), "{e}");
    let f = parse("#1=IFCA(#7);").unwrap();
    assert_eq!(f.dangling, vec![(1, 7)]);
    let e = parse("#1=IFCA('C:\\path');").unwrap_err().to_string();
    assert!(e.contains("backslash"), "{e}");
    let e = parse("#1=IFCA(1);;").unwrap_err().to_string();
    assert!(e.contains("line 8"), "{e}");
    let e = parse("#1=IFCA('x);").unwrap_err().to_string();
    assert!(e.contains("unterminated"), "{e}");
}

#[test]
fn comments_are_skipped() {
    let f = parse("/* a \\ comment\n over lines */ #1=IFCA(/*x*/1);").unwrap();
    assert_eq!(f.get(1).unwrap().line, 9);
}

#[test]
fn header_is_strict() {
    let bad = wrap("#1=IFCA(1);").replace("'2;1'", "'2;1','extra'");
    let e = parse_step(bad.as_bytes(), Path::new("t"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("FILE_DESCRIPTION has 3 parameters"), "{e}");
    let bom = format!("\u{feff}{}", wrap("#1=IFCA(1);"));
    assert!(parse_step(bom.as_bytes(), Path::new("t")).is_err());
}

#[test]
fn complex_instance() {
    let f = parse("#1=(IFCA(1)IFCB(#1));").unwrap();
    assert_eq!(f.get(1).unwrap().class, "IFCA+IFCB");
    assert_eq!(f.get(1).unwrap().args.len(), 2);
}
