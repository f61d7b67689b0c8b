//! Setting one field of one object: what a calibration grid point changes.

use crate::{closest, objects, render, IdfError};

/// Which field of an object, as a user names it.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldRef {
    /// 1-based, counting the first field after the class (usually the name)
    /// as 1, as IDF Editor numbers them.
    Position(usize),
    /// The field's name in EnergyPlus's IDD (`Fan Total Efficiency`).
    Name(String),
}

/// The 0-based index into [`crate::Object::fields`] of `field` for objects
/// of `class`; names are looked up in the IDD text (`Energy+.idd`).
pub fn field_index(field: &FieldRef, class: &str, idd: Option<&str>) -> Result<usize, IdfError> {
    match field {
        FieldRef::Position(0) => Err(IdfError::NoSuchField { class: class.into(), field: "0".into(), known: vec![] }),
        FieldRef::Position(n) => Ok(n - 1),
        FieldRef::Name(name) => {
            let known = idd.map(|idd| idd_fields(idd, class)).unwrap_or_default();
            known.iter().position(|f| f.eq_ignore_ascii_case(name.trim())).ok_or_else(|| IdfError::NoSuchField {
                class: class.into(),
                field: name.clone(),
                known: closest(name, known.iter().map(String::as_str)),
            })
        }
    }
}

/// The field names of `class` in IDD text, in order: each `A1 , \field Name`
/// or `N3 ; \field Name` line of the class's definition.
pub fn idd_fields(idd: &str, class: &str) -> Vec<String> {
    let mut lines = idd.lines();
    let header = |line: &str| line.trim_end().strip_suffix(',').is_some_and(|c| c.trim().eq_ignore_ascii_case(class));
    if lines.by_ref().find(|line| !line.starts_with([' ', '\t', '\\', '!']) && header(line)).is_none() {
        return vec![];
    }
    let mut fields = Vec::new();
    for line in lines {
        if !line.is_empty() && !line.starts_with([' ', '\t', '\\', '!']) {
            break;
        }
        let trimmed = line.trim_start();
        let is_field = trimmed.starts_with(['A', 'N']) && trimmed[1..].starts_with(|c: char| c.is_ascii_digit());
        if let (true, Some((_, name))) = (is_field, trimmed.split_once("\\field")) {
            fields.push(name.trim().to_owned());
        }
    }
    fields
}

/// `text` with field `index` (0-based, see [`field_index`]) of the object of
/// `class` named `name` set to `value`. The object is rewritten without its
/// comments; everything else stays byte for byte.
pub fn with_field(text: &str, class: &str, name: &str, index: usize, value: &str) -> Result<String, IdfError> {
    let objects = objects(text)?;
    let object = objects
        .iter()
        .find(|o| o.is(class) && o.name().is_some_and(|n| n.eq_ignore_ascii_case(name)))
        .ok_or_else(|| IdfError::UnknownObject {
            class: class.into(),
            name: name.into(),
            suggestions: closest(name, objects.iter().filter(|o| o.is(class)).filter_map(|o| o.name())),
        })?;
    let mut fields = object.fields.clone();
    if index >= fields.len() {
        fields.resize(index + 1, String::new());
    }
    fields[index] = value.to_owned();
    let mut copy = String::with_capacity(text.len() + value.len());
    copy.push_str(&text[..object.span.start]);
    copy.push_str(&render(&object.class, &fields));
    copy.push_str(&text[object.span.end..]);
    Ok(copy)
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDD: &str = "\\group Simulation Parameters\n\nVersion,\n  \\memo Specifies the EnergyPlus version\n  A1 ; \\field Version Identifier\n\nMaterial,\n       \\memo Regular materials\n  A1 , \\field Name\n       \\required-field\n  A2 , \\field Roughness\n  N1 , \\field Thickness\n       \\units m\n  N2 ; \\field Conductivity\n\nMaterial:NoMass,\n  A1 , \\field Name\n";

    #[test]
    fn fields_are_found_by_idd_name_or_position() {
        assert_eq!(idd_fields(IDD, "material"), ["Name", "Roughness", "Thickness", "Conductivity"]);
        let cases = [
            (FieldRef::Name("thickness".into()), Ok(2)),
            (FieldRef::Position(3), Ok(2)),
            (FieldRef::Name("Version Identifier".into()), Err("Material has no field \"Version Identifier\"")),
            (FieldRef::Name("Thicknes".into()), Err("(did you mean \"Thickness\"?)")),
        ];
        for (field, expected) in cases {
            match (field_index(&field, "Material", Some(IDD)), expected) {
                (Ok(index), Ok(want)) => assert_eq!(index, want),
                (Err(error), Err(want)) => assert!(error.to_string().contains(want), "{error}"),
                (got, want) => panic!("{field:?}: {got:?}, wanted {want:?}"),
            }
        }
    }

    #[test]
    fn one_field_changes_and_the_rest_stays() {
        let text = "Version, 25.2;\n! keep me\nMaterial, Wall Insulation, MediumRough, 0.08, 0.04;\nMaterial, Brick, Rough, 0.1, 0.89;\n";
        let copy = with_field(text, "material", "wall insulation", 2, "0.16").unwrap();
        assert_eq!(
            copy,
            "Version, 25.2;\n! keep me\nMaterial,\n  Wall Insulation,\n  MediumRough,\n  0.16,\n  0.04;\nMaterial, Brick, Rough, 0.1, 0.89;\n"
        );
        let error = with_field(text, "Material", "Wall Insulaton", 2, "1").unwrap_err().to_string();
        assert_eq!(error, "no Material named \"Wall Insulaton\" in the IDF (did you mean \"Wall Insulation\"?)");
        let longer = with_field(text, "Material", "Brick", 5, "0.7").unwrap();
        assert!(longer.contains("  0.89,\n  ,\n  0.7;"), "{longer}");
    }
}
