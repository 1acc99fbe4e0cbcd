//! A reader for the YAML that `cv::FileStorage` writes (and the plain YAML of ROS camera_info
//! files, which use the same subset).
//!
//! A dedicated parser rather than a YAML 1.2 library: FileStorage's first line `%YAML:1.0` is not
//! a valid directive, its flow maps omit the space after the colon (`{ p:1, q:r }`), and its
//! `!!opencv-matrix` tags must become matrices whose size is checked against the values present.
//! Supported: block maps and sequences by indentation, flow `[ … ]` and `{ … }` spanning lines,
//! plain, single- and double-quoted scalars, comments, tags. Anchors, aliases and block scalars
//! (`|`, `>`) are refused; FileStorage never writes them.

use std::collections::HashSet;
use std::path::Path;

use crate::io::IoError;
use crate::io::calib::opencv_nodes::{
    FsMap, FsMatrix, FsNode, FsScalar, MAX_NESTING, OPENCV_YAML, line_at,
};

/// Parses FileStorage YAML into its top-level map.
///
/// # Errors
/// [`IoError::Format`] naming the line and what is wrong.
pub fn parse_opencv_yaml(text: &str, path: &Path) -> Result<FsMap, IoError> {
    let mut p = Parser {
        text,
        b: text.as_bytes(),
        pos: 0,
        path,
        depth: 0,
    };
    p.document()
}

struct Parser<'a> {
    text: &'a str,
    b: &'a [u8],
    pos: usize,
    path: &'a Path,
    depth: usize,
}

fn is_blank_or_end(c: Option<u8>) -> bool {
    matches!(c, None | Some(b' ' | b'\t' | b'\n' | b'\r'))
}

impl Parser<'_> {
    fn err(&self, at: usize, reason: impl Into<String>) -> IoError {
        let line = line_at(self.b, at);
        IoError::format(OPENCV_YAML, self.path, Some(format!("line {line}")), reason)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.pos).copied()
    }

    fn peek_at(&self, offset: usize) -> Option<u8> {
        self.b.get(self.pos + offset).copied()
    }

    fn starts_with(&self, s: &str) -> bool {
        self.b
            .get(self.pos..)
            .is_some_and(|rest| rest.starts_with(s.as_bytes()))
    }

    fn col(&self) -> usize {
        let before = self.b.get(..self.pos).unwrap_or_default();
        before
            .iter()
            .rposition(|&c| c == b'\n')
            .map_or(self.pos, |nl| self.pos - nl - 1)
    }

    fn enter(&mut self) -> Result<(), IoError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(self.err(
                self.pos,
                format!("nesting deeper than {MAX_NESTING} levels"),
            ));
        }
        Ok(())
    }

    fn leave(&mut self) {
        self.depth = self.depth.saturating_sub(1);
    }

    fn skip_inline_spaces(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t')) {
            self.pos += 1;
        }
    }

    fn skip_to_line_end(&mut self) {
        while !matches!(self.peek(), None | Some(b'\n')) {
            self.pos += 1;
        }
    }

    /// Skips spaces, newlines and comments.
    fn skip_ws(&mut self) {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\r' | b'\n') => self.pos += 1,
                Some(b'#') => self.skip_to_line_end(),
                _ => return,
            }
        }
    }

    /// After inline spaces: the line holds nothing more (or only a comment).
    fn at_line_end(&mut self) -> bool {
        self.skip_inline_spaces();
        matches!(self.peek(), None | Some(b'\n' | b'\r' | b'#'))
    }

    fn end_of_line(&mut self) -> Result<(), IoError> {
        if self.at_line_end() {
            Ok(())
        } else {
            Err(self.err(self.pos, "unexpected text after the value"))
        }
    }

    fn at_doc_end(&self) -> bool {
        self.col() == 0
            && (self.starts_with("---") || self.starts_with("..."))
            && is_blank_or_end(self.peek_at(3))
    }

    fn is_seq_item(&self) -> bool {
        self.peek() == Some(b'-') && is_blank_or_end(self.peek_at(1))
    }

    fn document(&mut self) -> Result<FsMap, IoError> {
        if self.starts_with("\u{feff}") {
            self.pos += 3;
        }
        loop {
            self.skip_ws();
            if self.peek() == Some(b'%') {
                // `%YAML:1.0` (FileStorage) or `%YAML 1.x`: nothing in it changes the parse.
                self.skip_to_line_end();
            } else {
                break;
            }
        }
        if self.at_doc_end() && self.starts_with("---") {
            self.pos += 3;
            self.skip_inline_spaces();
            if self.peek() == Some(b'!') {
                self.tag();
            }
            self.end_of_line()?;
        }
        self.skip_ws();
        if self.peek().is_none() || self.at_doc_end() {
            return Ok(FsMap::default());
        }
        if self.is_seq_item() || matches!(self.peek(), Some(b'[' | b'{')) {
            return Err(self.err(self.pos, "the top-level node is not a map of keys"));
        }
        let indent = self.col();
        let map = self.block_map(indent, "")?;
        self.skip_ws();
        if self.peek().is_some() && !self.at_doc_end() {
            return Err(self.err(self.pos, "unexpected indentation"));
        }
        Ok(map)
    }

    fn block_map(&mut self, indent: usize, parent: &str) -> Result<FsMap, IoError> {
        self.enter()?;
        let mut map = FsMap::default();
        let mut seen = HashSet::new();
        loop {
            self.skip_ws();
            if self.peek().is_none() || self.at_doc_end() {
                break;
            }
            let col = self.col();
            if col < indent {
                break;
            }
            if col > indent {
                return Err(self.err(
                    self.pos,
                    format!("unexpected indentation (column {col}, expected {indent})"),
                ));
            }
            if self.is_seq_item() {
                if map.entries.is_empty() {
                    return Err(self.err(self.pos, "a sequence item where a key was expected"));
                }
                break;
            }
            let at = self.pos;
            let key = self.block_key()?;
            if !seen.insert(key.clone()) {
                return Err(self.err(at, format!("duplicate key `{key}`")));
            }
            let full = if parent.is_empty() {
                key.clone()
            } else {
                format!("{parent}.{key}")
            };
            let value = self.block_value(indent, &full)?;
            map.entries.push((key, value));
        }
        self.leave();
        Ok(map)
    }

    /// A key and its colon, in block context.
    fn block_key(&mut self) -> Result<String, IoError> {
        let at = self.pos;
        let key = if matches!(self.peek(), Some(b'"' | b'\'')) {
            let k = self.quoted()?;
            self.skip_inline_spaces();
            if self.peek() != Some(b':') {
                return Err(self.err(at, "expected `:` after the key"));
            }
            self.pos += 1;
            k
        } else {
            loop {
                match self.peek() {
                    Some(b':') if is_blank_or_end(self.peek_at(1)) => break,
                    None | Some(b'\n' | b'\r') => {
                        return Err(self.err(at, "expected `key: value`"));
                    }
                    _ => self.pos += 1,
                }
            }
            let k = self.slice(at, self.pos).trim_end().to_string();
            self.pos += 1;
            k
        };
        if key.is_empty() {
            return Err(self.err(at, "empty key"));
        }
        Ok(key)
    }

    fn slice(&self, from: usize, to: usize) -> &str {
        self.text.get(from..to).unwrap_or_default()
    }

    /// The value after `key:` whose line starts at column `indent`.
    fn block_value(&mut self, indent: usize, key: &str) -> Result<FsNode, IoError> {
        self.skip_inline_spaces();
        let at = self.pos;
        let tag = self.optional_tag();
        let node = if self.at_line_end() {
            self.nested_block(indent, key, true)?
        } else {
            let n = self.inline_value(key)?;
            self.end_of_line()?;
            n
        };
        self.apply_tag(tag, node, key, at)
    }

    /// A value that starts on a following line, deeper than `indent` (a sequence may also sit at
    /// `indent` under a map key, as YAML allows).
    fn nested_block(
        &mut self,
        indent: usize,
        key: &str,
        seq_at_same_indent: bool,
    ) -> Result<FsNode, IoError> {
        let save = self.pos;
        self.skip_ws();
        if self.peek().is_none() || self.at_doc_end() {
            return Ok(FsNode::Scalar(FsScalar::plain("")));
        }
        let col = self.col();
        if col > indent || (seq_at_same_indent && col == indent && self.is_seq_item()) {
            if self.is_seq_item() {
                self.block_seq(col, key)
            } else {
                Ok(FsNode::Map(self.block_map(col, key)?))
            }
        } else {
            self.pos = save;
            Ok(FsNode::Scalar(FsScalar::plain("")))
        }
    }

    fn block_seq(&mut self, indent: usize, key: &str) -> Result<FsNode, IoError> {
        self.enter()?;
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            if self.peek().is_none() || self.at_doc_end() {
                break;
            }
            let col = self.col();
            if col < indent || !self.is_seq_item() {
                if col > indent {
                    return Err(self.err(self.pos, "unexpected indentation in a sequence"));
                }
                break;
            }
            if col > indent {
                return Err(self.err(self.pos, "unexpected indentation in a sequence"));
            }
            self.pos += 1;
            let item_key = format!("{key}[{}]", items.len());
            items.push(self.seq_item(indent, &item_key)?);
        }
        self.leave();
        Ok(FsNode::Seq(items))
    }

    fn seq_item(&mut self, indent: usize, key: &str) -> Result<FsNode, IoError> {
        self.skip_inline_spaces();
        let at = self.pos;
        let tag = self.optional_tag();
        let node = if self.at_line_end() {
            self.nested_block(indent, key, false)?
        } else if self.inline_map_follows() {
            let col = self.col();
            FsNode::Map(self.block_map(col, key)?)
        } else {
            let n = self.inline_value(key)?;
            self.end_of_line()?;
            n
        };
        self.apply_tag(tag, node, key, at)
    }

    /// Whether the rest of the line is `key: …` (a map that starts on a `- ` line).
    fn inline_map_follows(&self) -> bool {
        if matches!(
            self.peek(),
            Some(b'[' | b'{' | b'"' | b'\'' | b'!' | b'&' | b'*' | b'|' | b'>' | b'-')
        ) {
            return false;
        }
        let mut i = self.pos;
        while let Some(&c) = self.b.get(i) {
            match c {
                b'\n' | b'\r' => return false,
                b'#' if i > 0 && matches!(self.b.get(i - 1), Some(b' ' | b'\t')) => return false,
                b':' if is_blank_or_end(self.b.get(i + 1).copied()) => return true,
                _ => i += 1,
            }
        }
        false
    }

    fn optional_tag(&mut self) -> Option<String> {
        if self.peek() == Some(b'!') {
            let t = self.tag();
            self.skip_inline_spaces();
            Some(t)
        } else {
            None
        }
    }

    fn tag(&mut self) -> String {
        let at = self.pos;
        while !is_blank_or_end(self.peek())
            && !matches!(self.peek(), Some(b',' | b'[' | b']' | b'{' | b'}'))
        {
            self.pos += 1;
        }
        self.slice(at, self.pos).to_string()
    }

    fn apply_tag(
        &self,
        tag: Option<String>,
        node: FsNode,
        key: &str,
        at: usize,
    ) -> Result<FsNode, IoError> {
        let Some(tag) = tag else { return Ok(node) };
        match tag.trim_start_matches('!') {
            "opencv-matrix" => match node {
                FsNode::Map(m) => Ok(FsNode::Matrix(FsMatrix::from_map(
                    &m,
                    OPENCV_YAML,
                    key,
                    self.path,
                    None,
                )?)),
                _ => Err(self.err(at, format!("`{key}`: an opencv-matrix that is not a map"))),
            },
            "opencv-nd-matrix" => Err(self.err(
                at,
                format!("`{key}` is an opencv-nd-matrix (N-dimensional); only 2-D matrices are supported"),
            )),
            "binary" => Err(self.err(
                at,
                format!("`{key}` holds base64 (!!binary) data, which is not supported; save without WRITE_BASE64"),
            )),
            _ => Ok(node),
        }
    }

    /// A value on the current line, in block context.
    fn inline_value(&mut self, key: &str) -> Result<FsNode, IoError> {
        match self.peek() {
            Some(b'[') => self.flow_seq(key),
            Some(b'{') => self.flow_map(key),
            Some(b'"' | b'\'') => Ok(FsNode::Scalar(FsScalar::string(self.quoted()?))),
            Some(b'|' | b'>') => {
                Err(self.err(self.pos, "block scalars (`|`, `>`) are not supported"))
            }
            Some(b'&' | b'*') => {
                Err(self.err(self.pos, "YAML anchors and aliases are not supported"))
            }
            _ => {
                let at = self.pos;
                loop {
                    match self.peek() {
                        None | Some(b'\n' | b'\r') => break,
                        Some(b'#')
                            if matches!(
                                self.pos.checked_sub(1).and_then(|i| self.b.get(i)),
                                Some(b' ' | b'\t')
                            ) =>
                        {
                            break;
                        }
                        _ => self.pos += 1,
                    }
                }
                Ok(FsNode::Scalar(FsScalar::plain(
                    self.slice(at, self.pos).trim(),
                )))
            }
        }
    }

    fn flow_seq(&mut self, key: &str) -> Result<FsNode, IoError> {
        let open = self.pos;
        self.pos += 1;
        self.enter()?;
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b']') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.err(open, "`[` is never closed")),
                _ => {}
            }
            let item_key = format!("{key}[{}]", items.len());
            items.push(self.flow_item(&item_key)?);
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b']') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.err(open, "`[` is never closed")),
                Some(_) => return Err(self.err(self.pos, "expected `,` or `]` in a list")),
            }
        }
        self.leave();
        Ok(FsNode::Seq(items))
    }

    fn flow_map(&mut self, key: &str) -> Result<FsNode, IoError> {
        let open = self.pos;
        self.pos += 1;
        self.enter()?;
        let mut map = FsMap::default();
        let mut seen = HashSet::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b'}') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.err(open, "`{` is never closed")),
                _ => {}
            }
            let at = self.pos;
            let k = if matches!(self.peek(), Some(b'"' | b'\'')) {
                self.quoted()?
            } else {
                // FileStorage writes `{ p:1 }`: the key ends at the first colon.
                while !matches!(self.peek(), None | Some(b':' | b',' | b'}' | b'\n' | b'\r')) {
                    self.pos += 1;
                }
                self.slice(at, self.pos).trim().to_string()
            };
            self.skip_ws();
            if self.peek() != Some(b':') || k.is_empty() {
                return Err(self.err(at, "expected `key: value` in a `{ }` map"));
            }
            self.pos += 1;
            if !seen.insert(k.clone()) {
                return Err(self.err(at, format!("duplicate key `{k}`")));
            }
            let full = format!("{key}.{k}");
            let v = self.flow_item(&full)?;
            map.entries.push((k, v));
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.err(open, "`{` is never closed")),
                Some(_) => return Err(self.err(self.pos, "expected `,` or `}` in a map")),
            }
        }
        self.leave();
        Ok(FsNode::Map(map))
    }

    fn flow_item(&mut self, key: &str) -> Result<FsNode, IoError> {
        self.skip_ws();
        let at = self.pos;
        let tag = self.optional_tag();
        self.skip_ws();
        let node = match self.peek() {
            Some(b'[') => self.flow_seq(key)?,
            Some(b'{') => self.flow_map(key)?,
            Some(b'"' | b'\'') => FsNode::Scalar(FsScalar::string(self.quoted()?)),
            Some(b'&' | b'*') => {
                return Err(self.err(self.pos, "YAML anchors and aliases are not supported"));
            }
            _ => {
                let from = self.pos;
                while !matches!(
                    self.peek(),
                    None | Some(b',' | b']' | b'}' | b'\n' | b'\r' | b'#')
                ) {
                    self.pos += 1;
                }
                let text = self.slice(from, self.pos).trim();
                if text.is_empty() {
                    return Err(self.err(from, "empty item in a list or map"));
                }
                FsNode::Scalar(FsScalar::plain(text))
            }
        };
        self.apply_tag(tag, node, key, at)
    }

    /// A single- or double-quoted scalar on one line; escapes decoded.
    fn quoted(&mut self) -> Result<String, IoError> {
        let open = self.pos;
        let quote = self.peek();
        self.pos += 1;
        let mut out: Vec<u8> = Vec::new();
        loop {
            let Some(c) = self.peek() else {
                return Err(self.err(open, "unterminated quoted string"));
            };
            self.pos += 1;
            match (quote, c) {
                (_, b'\n') => return Err(self.err(open, "unterminated quoted string")),
                (Some(b'\''), b'\'') => {
                    if self.peek() == Some(b'\'') {
                        self.pos += 1;
                        out.push(b'\'');
                    } else {
                        break;
                    }
                }
                (Some(b'"'), b'"') => break,
                (Some(b'"'), b'\\') => {
                    let Some(e) = self.peek() else {
                        return Err(self.err(open, "unterminated quoted string"));
                    };
                    self.pos += 1;
                    match e {
                        b'n' => out.push(b'\n'),
                        b't' => out.push(b'\t'),
                        b'r' => out.push(b'\r'),
                        b'0' => out.push(0),
                        b'x' => {
                            let hex = self.slice(self.pos, self.pos + 2);
                            let v = u8::from_str_radix(hex, 16)
                                .map_err(|_| self.err(self.pos, "bad `\\x` escape"))?;
                            self.pos += 2;
                            out.push(v);
                        }
                        b'u' => {
                            let hex = self.slice(self.pos, self.pos + 4);
                            let ch = u32::from_str_radix(hex, 16)
                                .ok()
                                .and_then(char::from_u32)
                                .ok_or_else(|| self.err(self.pos, "bad `\\u` escape"))?;
                            self.pos += 4;
                            let mut buf = [0u8; 4];
                            out.extend_from_slice(ch.encode_utf8(&mut buf).as_bytes());
                        }
                        other => out.push(other),
                    }
                }
                _ => out.push(c),
            }
        }
        Ok(String::from_utf8_lossy(&out).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<FsMap, IoError> {
        parse_opencv_yaml(text, Path::new("t.yml"))
    }

    #[test]
    fn reads_what_cv2_writes() {
        let text = "%YAML:1.0\n---\nimage_width: 1280\nM1: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 2.5,\n       -3e-05, .Inf ]\nname: \"a: b\"\n# comment\nseq:\n   - 1\n   - two\n   -\n      a: 1\n   - [ 1, 2 ]\nmap:\n   x: 1.5\n   inner: { p:1, q:r }\n";
        let m = parse(text).unwrap();
        assert_eq!(
            m.get("image_width").unwrap().as_scalar().unwrap().as_i64(),
            Some(1280)
        );
        let mat = m.get("M1").unwrap().as_matrix().unwrap();
        assert_eq!((mat.rows, mat.cols), (2, 2));
        assert_eq!(mat.data[..3], [1.0, 2.5, -3e-5]);
        assert_eq!(mat.data[3], f64::INFINITY);
        assert_eq!(m.get("name").unwrap().as_scalar().unwrap().text, "a: b");
        let FsNode::Seq(seq) = m.get("seq").unwrap() else {
            panic!()
        };
        assert_eq!(seq.len(), 4);
        assert_eq!(seq[1].as_scalar().unwrap().text, "two");
        assert!(seq[2].as_map().unwrap().get("a").is_some());
        let inner = m
            .get("map")
            .unwrap()
            .as_map()
            .unwrap()
            .get("inner")
            .unwrap();
        assert_eq!(
            inner
                .as_map()
                .unwrap()
                .get("q")
                .unwrap()
                .as_scalar()
                .unwrap()
                .text,
            "r"
        );
    }

    #[test]
    fn ros_style_yaml_parses() {
        let text = "image_width: 640\ncamera_name: narrow_stereo/left\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [430.2,    0.     , 306.6,\n           0.     , 430.5, 227.2,\n           0.     ,    0.     ,    1.     ]\ndistortion_model: plumb_bob\n";
        let m = parse(text).unwrap();
        let k = m.get("camera_matrix").unwrap().as_map().unwrap();
        let FsNode::Seq(d) = k.get("data").unwrap() else {
            panic!()
        };
        assert_eq!(d.len(), 9);
        assert_eq!(d[8].as_scalar().unwrap().as_f64(), Some(1.0));
    }

    #[test]
    fn matrix_size_must_match_data() {
        let text = "%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 1000000\n   cols: 1000000\n   dt: d\n   data: [ 1., 2., 3., 4., 5., 6., 7., 8., 9. ]\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(
            e.contains("key M1") && e.contains("1000000") && e.contains("holds 9"),
            "{e}"
        );
        let text = "%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 9223372036854775807\n   cols: 9223372036854775807\n   dt: \"4d\"\n   data: [ 1. ]\n";
        assert!(parse(text).is_err());
    }

    #[test]
    fn refusals_are_explicit() {
        let nd = "%YAML:1.0\n---\nnd: !!opencv-nd-matrix\n   sizes: [ 2, 2, 2 ]\n   dt: d\n   data: [ 0., 0., 0., 0., 0., 0., 0., 0. ]\n";
        assert!(
            parse(nd)
                .unwrap_err()
                .to_string()
                .contains("opencv-nd-matrix")
        );
        assert!(
            parse("a: &x 1\n")
                .unwrap_err()
                .to_string()
                .contains("anchors")
        );
        assert!(
            parse("a: |\n  x\n")
                .unwrap_err()
                .to_string()
                .contains("block scalars")
        );
        assert!(
            parse("a: 1\na: 2\n")
                .unwrap_err()
                .to_string()
                .contains("duplicate key `a`")
        );
        let e = parse("a: 1\n  b: 2\n").unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        assert!(
            parse("a: [1, 2\n")
                .unwrap_err()
                .to_string()
                .contains("never closed")
        );
        let deep = format!("a: {}{}\n", "[".repeat(100), "]".repeat(100));
        assert!(parse(&deep).unwrap_err().to_string().contains("nesting"));
    }

    #[test]
    fn empty_and_header_only_documents_are_empty_maps() {
        assert!(parse("").unwrap().entries.is_empty());
        assert!(parse("%YAML:1.0\n---\n").unwrap().entries.is_empty());
        assert!(parse("%YAML:1.0\n").unwrap().entries.is_empty());
    }

    #[test]
    fn second_document_is_ignored() {
        let m = parse("%YAML:1.0\n---\na: 1\n---\nb: 2\n").unwrap();
        assert_eq!(m.entries.len(), 1);
    }
}
