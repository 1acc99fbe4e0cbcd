//! A reader for the XML that `cv::FileStorage` writes:
//! `<?xml version="1.0"?><opencv_storage><M1 type_id="opencv-matrix"><rows>3</rows>…`.
//!
//! FileStorage XML is a small, regular subset of XML: elements named by their key, text content
//! holding whitespace-separated scalars (a sequence when there are several), `<_>` elements for
//! nested sequence items, `type_id` attributes, comments and the five standard entities. That is
//! read here directly, into the same tree as the YAML reader.

use std::collections::HashSet;
use std::path::Path;

use crate::io::IoError;
use crate::io::calib::opencv_nodes::{
    FsMap, FsMatrix, FsNode, FsScalar, MAX_NESTING, OPENCV_XML, line_at,
};

/// Parses FileStorage XML into its top-level map.
///
/// # Errors
/// [`IoError::Format`] naming the line and what is wrong.
pub fn parse_opencv_xml(text: &str, path: &Path) -> Result<FsMap, IoError> {
    let mut p = Xml {
        text,
        b: text.as_bytes(),
        pos: 0,
        path,
        depth: 0,
    };
    p.document()
}

struct Xml<'a> {
    text: &'a str,
    b: &'a [u8],
    pos: usize,
    path: &'a Path,
    depth: usize,
}

enum Item {
    Token(FsScalar),
    Child(String, FsNode),
}

impl Xml<'_> {
    fn err(&self, at: usize, reason: impl Into<String>) -> IoError {
        let line = line_at(self.b, at);
        IoError::format(OPENCV_XML, self.path, Some(format!("line {line}")), reason)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.pos).copied()
    }

    fn starts_with(&self, s: &str) -> bool {
        self.b
            .get(self.pos..)
            .is_some_and(|rest| rest.starts_with(s.as_bytes()))
    }

    fn slice(&self, from: usize, to: usize) -> &str {
        self.text.get(from..to).unwrap_or_default()
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\r' | b'\n')) {
            self.pos += 1;
        }
    }

    /// Skips past `end`, or fails naming `what`.
    fn skip_past(&mut self, end: &str, what: &str) -> Result<(), IoError> {
        let at = self.pos;
        let rest = self.b.get(self.pos..).unwrap_or_default();
        match rest.windows(end.len()).position(|w| w == end.as_bytes()) {
            Some(i) => {
                self.pos += i + end.len();
                Ok(())
            }
            None => Err(self.err(at, format!("unterminated {what}"))),
        }
    }

    /// Skips whitespace, comments, processing instructions and declarations.
    fn skip_misc(&mut self) -> Result<(), IoError> {
        loop {
            self.skip_ws();
            if self.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if self.starts_with("<?") {
                self.skip_past("?>", "`<?…?>` declaration")?;
            } else if self.starts_with("<!") {
                self.skip_past(">", "`<!…>` declaration")?;
            } else {
                return Ok(());
            }
        }
    }

    fn document(&mut self) -> Result<FsMap, IoError> {
        if self.starts_with("\u{feff}") {
            self.pos += 3;
        }
        self.skip_misc()?;
        let at = self.pos;
        if !self.starts_with("<") {
            return Err(self.err(at, "expected the `<opencv_storage>` element"));
        }
        let (name, attrs, empty) = self.open_tag()?;
        if name != "opencv_storage" {
            return Err(self.err(
                at,
                format!("root element is `<{name}>`, not `<opencv_storage>`"),
            ));
        }
        let _ = attrs;
        let node = if empty {
            FsNode::Map(FsMap::default())
        } else {
            self.content(&name, "")?
        };
        self.skip_misc()?;
        if self.peek().is_some() {
            return Err(self.err(self.pos, "text after `</opencv_storage>`"));
        }
        match node {
            FsNode::Map(m) => Ok(m),
            FsNode::Scalar(s) if s.text.is_empty() => Ok(FsMap::default()),
            _ => Err(self.err(at, "`<opencv_storage>` does not hold named elements")),
        }
    }

    /// `<name attr="v" …>` or `<name …/>`; returns the name, the `type_id` and whether it is empty.
    fn open_tag(&mut self) -> Result<(String, Option<String>, bool), IoError> {
        let at = self.pos;
        self.pos += 1;
        let name_at = self.pos;
        while !matches!(
            self.peek(),
            None | Some(b' ' | b'\t' | b'\r' | b'\n' | b'/' | b'>' | b'<')
        ) {
            self.pos += 1;
        }
        let name = self.slice(name_at, self.pos).to_string();
        if name.is_empty() {
            return Err(self.err(at, "element without a name"));
        }
        let mut type_id = None;
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b'>') => {
                    self.pos += 1;
                    return Ok((name, type_id, false));
                }
                Some(b'/') => {
                    self.pos += 1;
                    if self.peek() != Some(b'>') {
                        return Err(self.err(self.pos, "expected `/>`"));
                    }
                    self.pos += 1;
                    return Ok((name, type_id, true));
                }
                None | Some(b'<') => return Err(self.err(at, format!("unterminated tag <{name}"))),
                _ => {
                    let attr_at = self.pos;
                    while !matches!(self.peek(), None | Some(b'=' | b' ' | b'>' | b'/')) {
                        self.pos += 1;
                    }
                    let attr = self.slice(attr_at, self.pos).to_string();
                    self.skip_ws();
                    if self.peek() != Some(b'=') {
                        return Err(self.err(attr_at, format!("attribute `{attr}` has no value")));
                    }
                    self.pos += 1;
                    self.skip_ws();
                    let quote = self.peek();
                    if !matches!(quote, Some(b'"' | b'\'')) {
                        return Err(self.err(self.pos, "attribute value is not quoted"));
                    }
                    self.pos += 1;
                    let v_at = self.pos;
                    while self.peek().is_some() && self.peek() != quote {
                        self.pos += 1;
                    }
                    if self.peek().is_none() {
                        return Err(self.err(v_at, "unterminated attribute value"));
                    }
                    let value = decode_entities(self.slice(v_at, self.pos));
                    self.pos += 1;
                    if attr == "type_id" {
                        type_id = Some(value);
                    }
                }
            }
        }
    }

    /// The content of `<name>` up to its closing tag, as a map, a sequence or a scalar.
    fn content(&mut self, name: &str, key: &str) -> Result<FsNode, IoError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(self.err(
                self.pos,
                format!("nesting deeper than {MAX_NESTING} levels"),
            ));
        }
        let open_at = self.pos;
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            if self.starts_with("</") {
                let at = self.pos;
                self.pos += 2;
                let n_at = self.pos;
                while !matches!(self.peek(), None | Some(b'>' | b' ' | b'\n')) {
                    self.pos += 1;
                }
                let closing = self.slice(n_at, self.pos).to_string();
                self.skip_ws();
                if closing != name || self.peek() != Some(b'>') {
                    return Err(
                        self.err(at, format!("`</{closing}>` where `</{name}>` was expected"))
                    );
                }
                self.pos += 1;
                break;
            } else if self.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if self.starts_with("<![CDATA[") {
                return Err(self.err(self.pos, "CDATA sections are not supported"));
            } else if self.starts_with("<") {
                let at = self.pos;
                let (child, type_id, empty) = self.open_tag()?;
                let child_key = if key.is_empty() || child != "_" {
                    child.clone()
                } else {
                    format!("{key}[{}]", items.len())
                };
                let node = if empty {
                    FsNode::Scalar(FsScalar::plain(""))
                } else {
                    self.content(&child, &child_key)?
                };
                let node = self.apply_type(type_id, node, &child_key, at)?;
                items.push(Item::Child(child, node));
            } else if self.peek().is_none() {
                return Err(self.err(open_at, format!("`<{name}>` is never closed")));
            } else {
                items.push(Item::Token(self.token()?));
            }
        }
        self.depth -= 1;
        self.build(items, open_at)
    }

    fn build(&self, items: Vec<Item>, at: usize) -> Result<FsNode, IoError> {
        let named = items
            .iter()
            .any(|i| matches!(i, Item::Child(n, _) if n != "_"));
        if named {
            let mut map = FsMap::default();
            let mut seen = HashSet::new();
            for item in items {
                match item {
                    Item::Child(k, v) if k != "_" => {
                        if !seen.insert(k.clone()) {
                            return Err(self.err(at, format!("duplicate key `{k}`")));
                        }
                        map.entries.push((k, v));
                    }
                    _ => return Err(self.err(at, "text or `<_>` items mixed with named elements")),
                }
            }
            return Ok(FsNode::Map(map));
        }
        let mut seq: Vec<FsNode> = items
            .into_iter()
            .map(|i| match i {
                Item::Token(s) => FsNode::Scalar(s),
                Item::Child(_, n) => n,
            })
            .collect();
        Ok(match seq.len() {
            0 => FsNode::Scalar(FsScalar::plain("")),
            1 if matches!(seq.first(), Some(FsNode::Scalar(_))) => seq.remove(0),
            _ => FsNode::Seq(seq),
        })
    }

    fn apply_type(
        &self,
        type_id: Option<String>,
        node: FsNode,
        key: &str,
        at: usize,
    ) -> Result<FsNode, IoError> {
        match type_id.as_deref() {
            Some("opencv-matrix") => match node {
                FsNode::Map(m) => Ok(FsNode::Matrix(FsMatrix::from_map(
                    &m, OPENCV_XML, key, self.path, None,
                )?)),
                _ => Err(self.err(at, format!("`{key}`: an opencv-matrix without fields"))),
            },
            Some("opencv-nd-matrix") => Err(self.err(
                at,
                format!("`{key}` is an opencv-nd-matrix (N-dimensional); only 2-D matrices are supported"),
            )),
            Some("binary") => Err(self.err(
                at,
                format!("`{key}` holds base64 data, which is not supported; save without WRITE_BASE64"),
            )),
            _ => Ok(node),
        }
    }

    /// One whitespace-separated scalar of text content; `"…"` quotes a string with spaces.
    fn token(&mut self) -> Result<FsScalar, IoError> {
        let at = self.pos;
        if self.peek() == Some(b'"') {
            self.pos += 1;
            let from = self.pos;
            while !matches!(self.peek(), None | Some(b'"' | b'<')) {
                self.pos += 1;
            }
            if self.peek() != Some(b'"') {
                return Err(self.err(at, "unterminated quoted string"));
            }
            let s = decode_entities(self.slice(from, self.pos));
            self.pos += 1;
            return Ok(FsScalar::string(s));
        }
        while !matches!(
            self.peek(),
            None | Some(b' ' | b'\t' | b'\r' | b'\n' | b'<')
        ) {
            self.pos += 1;
        }
        Ok(FsScalar::plain(decode_entities(self.slice(at, self.pos))))
    }
}

/// Replaces `&lt; &gt; &amp; &quot; &apos; &#N; &#xN;`; anything else is kept as written.
fn decode_entities(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(rest.get(..i).unwrap_or_default());
        let after = rest.get(i..).unwrap_or_default();
        let end = after.find(';').filter(|&e| e <= 10);
        let decoded = end.and_then(|e| {
            let name = after.get(1..e)?;
            let ch = match name {
                "lt" => '<',
                "gt" => '>',
                "amp" => '&',
                "quot" => '"',
                "apos" => '\'',
                _ => {
                    let num = name.strip_prefix('#')?;
                    let v = match num.strip_prefix(['x', 'X']) {
                        Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                        None => num.parse().ok()?,
                    };
                    char::from_u32(v)?
                }
            };
            Some((ch, e + 1))
        });
        match decoded {
            Some((ch, len)) => {
                out.push(ch);
                rest = after.get(len..).unwrap_or_default();
            }
            None => {
                out.push('&');
                rest = after.get(1..).unwrap_or_default();
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<FsMap, IoError> {
        parse_opencv_xml(text, Path::new("t.xml"))
    }

    #[test]
    fn reads_what_cv2_writes() {
        let text = "<?xml version=\"1.0\"?>\n<opencv_storage>\n<seq>\n  1 \"two words\"\n  <_>\n    <a>1</a>\n    <M type_id=\"opencv-matrix\">\n      <rows>2</rows>\n      <cols>2</cols>\n      <dt>d</dt>\n      <data>\n        1. 0. 0. 1.</data></M></_></seq>\n<x>1.5</x>\n<s>\"a&lt;b &amp; &quot;c&quot;\"</s>\n<!-- hello -->\n<pts type_id=\"opencv-matrix\">\n  <rows>2</rows>\n  <cols>1</cols>\n  <dt>\"2f\"</dt>\n  <data>\n    0. 0. 0. 0.</data></pts>\n</opencv_storage>\n";
        let m = parse(text).unwrap();
        assert_eq!(m.get("x").unwrap().as_scalar().unwrap().as_f64(), Some(1.5));
        assert_eq!(m.get("s").unwrap().as_scalar().unwrap().text, "a<b & \"c\"");
        let FsNode::Seq(seq) = m.get("seq").unwrap() else {
            panic!()
        };
        assert_eq!(seq.len(), 3);
        assert_eq!(seq[1].as_scalar().unwrap().text, "two words");
        let inner = seq[2]
            .as_map()
            .unwrap()
            .get("M")
            .unwrap()
            .as_matrix()
            .unwrap();
        assert_eq!(inner.data, vec![1.0, 0.0, 0.0, 1.0]);
        let pts = m.get("pts").unwrap().as_matrix().unwrap();
        assert_eq!((pts.rows, pts.cols, pts.channels), (2, 1, 2));
    }

    #[test]
    fn bad_xml_is_refused_with_a_line() {
        let e = parse("<?xml version=\"1.0\"?>\n<opencv_storage>\n<a>1</b>\n</opencv_storage>\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("</a>"), "{e}");
        assert!(parse("<root></root>").is_err());
        assert!(parse("<opencv_storage><a>1</a>").is_err());
        let nd = "<opencv_storage><nd type_id=\"opencv-nd-matrix\"><sizes>2 2 2</sizes><dt>d</dt><data>0 0 0 0 0 0 0 0</data></nd></opencv_storage>";
        assert!(
            parse(nd)
                .unwrap_err()
                .to_string()
                .contains("opencv-nd-matrix")
        );
        let deep = format!(
            "<opencv_storage>{}{}</opencv_storage>",
            "<a>".repeat(100),
            "</a>".repeat(100)
        );
        assert!(parse(&deep).unwrap_err().to_string().contains("nesting"));
    }

    #[test]
    fn entities_decode() {
        assert_eq!(
            decode_entities("a&lt;b&#65;&#x42;&unknown;&"),
            "a<bAB&unknown;&"
        );
    }
}
