//! Reading IDF text into objects, keeping each object's place in the text so
//! that edits leave the rest of the file exactly as it was.
//!
//! ```text
//! idf     = *(space / comment / object)
//! object  = class *("," field) ";"
//! class   = field                      ; the first field names the class
//! field   = *(any but "," ";" "!")     ; trimmed; comments may sit between fields
//! comment = "!" *(any but LF) LF
//! ```

use std::ops::Range;

use nom::bytes::complete::{take_till, take_while};
use nom::character::complete::char;
use nom::{IResult, Parser};

/// One IDF object: its class, its fields (the name is `fields[0]` for
/// named classes), and where it stands in the text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Object {
    pub class: String,
    pub fields: Vec<String>,
    /// Byte range of the object, from its class to its `;`.
    pub span: Range<usize>,
    /// 1-based line of the class, for messages.
    pub line: usize,
}

impl Object {
    pub fn is(&self, class: &str) -> bool {
        self.class.eq_ignore_ascii_case(class)
    }

    /// The object's first field, its name for most classes.
    pub fn name(&self) -> Option<&str> {
        self.fields.first().map(String::as_str)
    }

    pub fn field(&self, index: usize) -> Option<&str> {
        self.fields.get(index).map(String::as_str).filter(|f| !f.is_empty())
    }
}

/// Text that is not an IDF.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct SyntaxError {
    pub line: usize,
    pub reason: String,
}

/// All objects of `text`, in order.
pub fn objects(text: &str) -> Result<Vec<Object>, SyntaxError> {
    let mut objects = Vec::new();
    let mut rest = text;
    loop {
        rest = skip_space_and_comments(rest);
        if rest.is_empty() {
            return Ok(objects);
        }
        let start = text.len() - rest.len();
        let line = text[..start].matches('\n').count() + 1;
        let (after, fields) = object(rest).map_err(|_| SyntaxError {
            line,
            reason: format!("object {:?} is not closed by ';'", rest.lines().next().unwrap_or("").trim()),
        })?;
        let mut fields = fields.into_iter();
        let class = fields.next().unwrap_or_default();
        if class.is_empty() {
            return Err(SyntaxError { line, reason: "an object without a class name".into() });
        }
        objects.push(Object { class, fields: fields.collect(), span: start..text.len() - after.len(), line });
        rest = after;
    }
}

/// `object = class *("," field) ";"`, comments allowed between fields.
fn object(input: &str) -> IResult<&str, Vec<String>> {
    let mut fields = Vec::new();
    let mut rest = input;
    loop {
        let (after, value) = field(rest)?;
        fields.push(value);
        let after = skip_space_and_comments(after);
        match after.chars().next() {
            Some(',') => rest = &after[1..],
            Some(';') => return Ok((&after[1..], fields)),
            _ => return Err(nom::Err::Error(nom::error::Error::new(after, nom::error::ErrorKind::Char))),
        }
    }
}

/// `field = *(any but "," ";" "!")`, after any comments, trimmed.
fn field(input: &str) -> IResult<&str, String> {
    let input = skip_space_and_comments(input);
    let (rest, text) = take_till(|c| c == ',' || c == ';' || c == '!').parse(input)?;
    Ok((rest, text.trim().to_owned()))
}

/// `*(space / comment)`
fn skip_space_and_comments(mut input: &str) -> &str {
    loop {
        let (rest, _) = take_while::<_, _, nom::error::Error<&str>>(char::is_whitespace)
            .parse(input)
            .expect("take_while cannot fail");
        match comment(rest) {
            Ok((after, ())) => input = after,
            Err(_) => return rest,
        }
    }
}

/// `comment = "!" *(any but LF)`
fn comment(input: &str) -> IResult<&str, ()> {
    let (rest, _) = char('!').parse(input)?;
    let (rest, _) = take_till(|c| c == '\n').parse(rest)?;
    Ok((rest, ()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_objects_fields_and_spans() {
        let text = "! header\nVersion, 25.2;\n\nZone,\n  OFFICE,   !- Name\n  0;  !- Direction\nOutput:Variable, *, Site Wind Speed, Timestep;";
        let objects = objects(text).unwrap();
        assert_eq!(objects.len(), 3);
        assert_eq!(objects[0].class, "Version");
        assert_eq!(objects[0].fields, ["25.2"]);
        assert_eq!(objects[1].fields, ["OFFICE", "0"]);
        assert_eq!(objects[1].line, 4);
        assert_eq!(&text[objects[1].span.clone()], "Zone,\n  OFFICE,   !- Name\n  0;");
        assert_eq!(objects[2].fields, ["*", "Site Wind Speed", "Timestep"]);
        assert!(objects[2].is("OUTPUT:VARIABLE"));
    }

    #[test]
    fn keeps_empty_fields() {
        let objects = objects("RunPeriod, Jan, 1, 1, , 1, 31, , ;").unwrap();
        assert_eq!(objects[0].fields, ["Jan", "1", "1", "", "1", "31", "", ""]);
        assert_eq!(objects[0].field(3), None);
    }

    #[test]
    fn an_unclosed_object_names_its_line() {
        let error = objects("Version, 25.2;\nZone,\n  OFFICE\n").unwrap_err();
        assert_eq!(error.line, 2);
        assert!(error.reason.contains("Zone"), "{error}");
    }
}
