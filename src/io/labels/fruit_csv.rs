//! Fruit position files: CSV `id,frame,class,u_px,v_px,x_m,y_m,z_m`, one row per fruit (or calyx),
//! positions in the left camera frame (DESIGN.md).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::{IoError, write_atomic};

const FORMAT: &str = "fruit CSV";
/// The header line, exactly.
pub const FRUIT_CSV_HEADER: &str = "id,frame,class,u_px,v_px,x_m,y_m,z_m";

/// One located fruit.
#[derive(Clone, Debug, PartialEq)]
pub struct FruitRow {
    /// Id, unique within its frame.
    pub id: u64,
    /// Frame (capture) number.
    pub frame: u64,
    /// Class name (`kiwi`, `calyx`).
    pub class: String,
    /// Pixel column of the located point in the left image.
    pub u_px: f64,
    /// Pixel row.
    pub v_px: f64,
    /// Position in the left camera frame, metres (x right, y down, z forward).
    pub xyz_m: [f64; 3],
}

/// Parses fruit CSV text; `path` names the file in errors.
///
/// # Errors
/// [`IoError::Format`] with the line: a header other than [`FRUIT_CSV_HEADER`], a row without
/// 8 columns, an id or frame that is not an integer, a non-finite number, an empty class.
pub fn parse_fruit_csv(text: &str, path: &Path) -> Result<Vec<FruitRow>, IoError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.trim() == FRUIT_CSV_HEADER => {}
        Some((i, h)) => {
            return Err(IoError::format(
                FORMAT,
                path,
                Some(format!("line {}", i + 1)),
                format!("header is `{}`, expected `{FRUIT_CSV_HEADER}`", h.trim()),
            ));
        }
        None => {
            return Err(IoError::format(
                FORMAT,
                path,
                None,
                format!("empty file; expected the header `{FRUIT_CSV_HEADER}`"),
            ));
        }
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let bad =
            |reason: String| IoError::format(FORMAT, path, Some(format!("line {}", i + 1)), reason);
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.len() != 8 {
            return Err(bad(format!("expected 8 columns, found {}", cols.len())));
        }
        let int = |k: usize, name: &str| {
            cols[k].parse::<u64>().map_err(|_| {
                bad(format!(
                    "{name} `{}` is not a non-negative integer",
                    cols[k]
                ))
            })
        };
        let num = |k: usize, name: &str| {
            cols[k]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("{name} `{}` is not a finite number", cols[k])))
        };
        if cols[2].is_empty() {
            return Err(bad("class is empty".into()));
        }
        rows.push(FruitRow {
            id: int(0, "id")?,
            frame: int(1, "frame")?,
            class: cols[2].to_owned(),
            u_px: num(3, "u_px")?,
            v_px: num(4, "v_px")?,
            xyz_m: [num(5, "x_m")?, num(6, "y_m")?, num(7, "z_m")?],
        });
    }
    Ok(rows)
}

/// Reads a fruit CSV file.
///
/// # Errors
/// [`IoError::Os`] when unreadable, else as [`parse_fruit_csv`].
pub fn read_fruit_csv(path: &Path) -> Result<Vec<FruitRow>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_fruit_csv(&text, path)
}

/// The CSV text: the header, then rows sorted by (frame, id); pixels with 3 decimals, metres with
/// 6 (a micrometre).
#[must_use]
pub fn fruit_csv_text(rows: &[FruitRow]) -> String {
    let mut sorted: Vec<&FruitRow> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.frame, r.id));
    let mut s = format!("{FRUIT_CSV_HEADER}\n");
    for r in sorted {
        let _ = writeln!(
            s,
            "{},{},{},{:.3},{:.3},{:.6},{:.6},{:.6}",
            r.id, r.frame, r.class, r.u_px, r.v_px, r.xyz_m[0], r.xyz_m[1], r.xyz_m[2]
        );
    }
    s
}

/// Writes a fruit CSV file atomically.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be written.
pub fn write_fruit_csv(path: &Path, rows: &[FruitRow]) -> Result<(), IoError> {
    write_atomic(path, fruit_csv_text(rows).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_sorted() {
        let rows = vec![
            FruitRow {
                id: 2,
                frame: 1,
                class: "calyx".into(),
                u_px: 10.25,
                v_px: 20.5,
                xyz_m: [0.1, -0.2, 1.05],
            },
            FruitRow {
                id: 1,
                frame: 1,
                class: "kiwi".into(),
                u_px: 1.0,
                v_px: 2.0,
                xyz_m: [0.0, 0.0, 0.9],
            },
        ];
        let text = fruit_csv_text(&rows);
        assert!(
            text.starts_with("id,frame,class,u_px,v_px,x_m,y_m,z_m\n1,1,kiwi,1.000,2.000,0.000000")
        );
        let back = parse_fruit_csv(&text, Path::new("f.csv")).unwrap();
        assert_eq!(back[0].id, 1);
        assert_eq!(back[1].xyz_m, [0.1, -0.2, 1.05]);
    }

    #[test]
    fn bad_rows_are_named() {
        let h = FRUIT_CSV_HEADER;
        for (text, needle) in [
            (String::new(), "empty file"),
            ("id,x\n".to_owned(), "header"),
            (format!("{h}\n1,0,kiwi,1,2,3,4\n"), "line 2"),
            (format!("{h}\n-1,0,kiwi,1,2,3,4,5\n"), "id"),
            (format!("{h}\n1,0,kiwi,1,2,inf,4,5\n"), "x_m"),
            (format!("{h}\n1,0,,1,2,3,4,5\n"), "class"),
        ] {
            let err = parse_fruit_csv(&text, Path::new("f.csv"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(needle) && err.ends_with("f.csv"),
                "{text:?}: {err}"
            );
        }
    }
}
