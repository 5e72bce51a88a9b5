//! VTK legacy `.vtk` files: unstructured grids and polydata, ASCII or binary.
//!
//! # What is read
//! - The header: `# vtk DataFile Version x.y`, a title line, then `ASCII` or
//!   `BINARY`, then `DATASET UNSTRUCTURED_GRID` or `DATASET POLYDATA` (other datasets
//!   are refused).
//! - `POINTS n type`: `3n` values. ASCII values may be laid out over lines in any
//!   way; binary ones are big-endian, of type `float`, `double`, `char`,
//!   `unsigned_char`, `short`, `unsigned_short`, `int`, `unsigned_int`, `long` and
//!   `unsigned_long` (taken as 8 bytes, as VTK writes them on 64-bit Linux) or
//!   `vtktypeint32`/`vtktypeint64` and their unsigned forms. Point `i` gets node id
//!   `i`. `POINTS` must come before the cells.
//! - Cells, in either layout: the classic `CELLS n size` followed by `size` integers
//!   (`k i0 … ik-1` per cell; 4-byte integers when binary), or that of VTK 5.1 and
//!   later, `CELLS n_offsets n_connectivity` followed by an `OFFSETS type` array and
//!   a `CONNECTIVITY type` array. Every point index must be below the point count.
//! - Unstructured grids: `CELLS` and `CELL_TYPES n` (one type per cell). Type 10
//!   (tetra) becomes a tet and type 5 (triangle) a triangle; types 12 (hexahedron),
//!   13 (wedge) and 14 (pyramid) are split into 6, 3 and 2 tets (see
//!   [`split`](super::split); the same split as the VTK XML and Gmsh readers); every
//!   other type is skipped and counted under a name such as `line2`, `quad4`,
//!   `tet10` (quadratic tetra) or `vtk_typeN`.
//! - Polydata: `POLYGONS` become triangles; a polygon with more than three points is
//!   split into a fan of triangles around its first point (right for the convex
//!   polygons meshes hold; a non-convex polygon would need a real triangulation), and
//!   one with fewer than three is skipped as `degenerate_polygon`. `VERTICES`,
//!   `LINES` and `TRIANGLE_STRIPS` are skipped and counted, per cell, as `point1` or
//!   `poly_vertex`, `line2` or `polyline`, and `triangle_strip`.
//! - `FIELD` blocks and `METADATA` blocks in the dataset part are skipped. Reading
//!   stops at the first `POINT_DATA` or `CELL_DATA`: the attributes that follow are
//!   not read (nor checked).

use super::build::{capacity, MeshBuilder};
use super::split::{split_cell, vtk_wedge, Shape};
use super::text::{err, parse_any_real, parse_coord, parse_int, show, Line, Result, Scanner};
use super::vtk_xml::vtk_type_name;
use super::{ImportOptions, Location, MeshError, MeshFile};
use glam::Vec3;

/// Reads a VTK legacy file (see the [module docs](self)).
///
/// # Errors
/// A [`MeshError`] at the malformed line (ASCII) or byte (binary): a header that is
/// not VTK legacy, an unsupported dataset or data type, a bad number, a non-finite
/// coordinate, a point index out of range, a cell whose point count does not fit
/// its type, counts that disagree with the data, or a file that ends before its data
/// (located at its end).
pub fn parse_vtk(bytes: &[u8], opts: &ImportOptions) -> std::result::Result<MeshFile, MeshError> {
    let mut sc = Scanner::new(bytes, None);
    let b = MeshBuilder::new(opts)?;
    let Some(first) = sc.next_line() else {
        return Err(err(Location::File, "the file is empty"));
    };
    let magic = b"# vtk datafile version";
    let starts = first
        .text
        .trim_ascii()
        .get(..magic.len())
        .is_some_and(|s| s.eq_ignore_ascii_case(magic));
    if !starts {
        return Err(err(
            first.at,
            "not a VTK legacy file: the first line must be `# vtk DataFile Version x.y`",
        ));
    }
    let truncated_header =
        |sc: &Scanner<'_>| err(sc.end(), "the file is truncated: its header ends early");
    if sc.next_line().is_none() {
        return Err(truncated_header(&sc));
    }
    let Some(enc) = sc.next_line() else {
        return Err(truncated_header(&sc));
    };
    let enc_word = enc.text.trim_ascii();
    let binary = if enc_word.eq_ignore_ascii_case(b"ASCII") {
        false
    } else if enc_word.eq_ignore_ascii_case(b"BINARY") {
        true
    } else {
        return Err(err(
            enc.at,
            format!(
                "expected `ASCII` or `BINARY` on the third line, found {}",
                show(enc_word)
            ),
        ));
    };
    let Some(ds) = sc.next_content_line() else {
        return Err(err(sc.end(), "the file is truncated: no DATASET line"));
    };
    let mut f = ds.fields();
    let kw = f.word("`DATASET`")?;
    if !kw.eq_ignore_ascii_case(b"DATASET") {
        return Err(err(
            ds.at,
            format!("expected `DATASET`, found {}", show(kw)),
        ));
    }
    let kind = f.word("the dataset type")?;
    let poly = if kind.eq_ignore_ascii_case(b"POLYDATA") {
        true
    } else if kind.eq_ignore_ascii_case(b"UNSTRUCTURED_GRID") {
        false
    } else {
        return Err(err(
            ds.at,
            format!(
                "DATASET {} is not supported (UNSTRUCTURED_GRID and POLYDATA are read)",
                String::from_utf8_lossy(kind)
            ),
        ));
    };
    f.finish("the DATASET line")?;
    if binary {
        sc.locate_by_byte();
    }
    let mut r = Reader {
        d: Data { sc, binary },
        b,
        points: None,
    };
    r.body(poly)?;
    Ok(r.b.finish())
}

/// A VTK scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    F32,
    F64,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
}

impl Ty {
    fn parse(tok: &[u8], at: Location) -> Result<Self> {
        let name = String::from_utf8_lossy(tok).to_ascii_lowercase();
        Ok(match name.as_str() {
            "float" | "vtktypefloat32" => Self::F32,
            "double" | "vtktypefloat64" => Self::F64,
            "char" | "signed_char" | "vtktypeint8" => Self::I8,
            "unsigned_char" | "vtktypeuint8" => Self::U8,
            "short" | "vtktypeint16" => Self::I16,
            "unsigned_short" | "vtktypeuint16" => Self::U16,
            "int" | "vtktypeint32" => Self::I32,
            "unsigned_int" | "vtktypeuint32" => Self::U32,
            "long" | "vtktypeint64" | "vtkidtype" => Self::I64,
            "unsigned_long" | "vtktypeuint64" => Self::U64,
            _ => return Err(err(at, format!("unsupported data type {}", show(tok)))),
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::F32 | Self::I32 | Self::U32 => 4,
            Self::F64 | Self::I64 | Self::U64 => 8,
        }
    }

    /// A big-endian value as `f64` (integers beyond 2⁵³ are rounded).
    fn real(self, b: &[u8]) -> f64 {
        match self {
            Self::F32 => b
                .try_into()
                .map_or(0.0, |a| f64::from(f32::from_be_bytes(a))),
            Self::F64 => b.try_into().map_or(0.0, f64::from_be_bytes),
            _ => self.int(b).map_or(f64::NAN, |v| v as f64),
        }
    }

    /// A big-endian integer, if this is an integer type (and the value fits `i64`).
    fn int(self, b: &[u8]) -> Option<i64> {
        Some(match self {
            Self::I8 => i64::from(i8::from_be_bytes(b.try_into().ok()?)),
            Self::U8 => i64::from(u8::from_be_bytes(b.try_into().ok()?)),
            Self::I16 => i64::from(i16::from_be_bytes(b.try_into().ok()?)),
            Self::U16 => i64::from(u16::from_be_bytes(b.try_into().ok()?)),
            Self::I32 => i64::from(i32::from_be_bytes(b.try_into().ok()?)),
            Self::U32 => i64::from(u32::from_be_bytes(b.try_into().ok()?)),
            Self::I64 => i64::from_be_bytes(b.try_into().ok()?),
            Self::U64 => i64::try_from(u64::from_be_bytes(b.try_into().ok()?)).ok()?,
            Self::F32 | Self::F64 => return None,
        })
    }
}

/// Cells as read: point indices (checked against the point count) and where each
/// cell's run of them starts.
#[derive(Debug, Default)]
struct Cells {
    offsets: Vec<usize>,
    conn: Vec<u32>,
}

impl Cells {
    fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    fn cell(&self, i: usize) -> &[u32] {
        match (self.offsets.get(i), self.offsets.get(i + 1)) {
            (Some(&a), Some(&b)) => self.conn.get(a..b).unwrap_or_default(),
            _ => &[],
        }
    }
}

/// The input and how its data is encoded.
struct Data<'a> {
    sc: Scanner<'a>,
    binary: bool,
}

struct Reader<'a> {
    d: Data<'a>,
    b: MeshBuilder,
    /// The point count, once `POINTS` is read.
    points: Option<usize>,
}

impl<'a> Data<'a> {
    fn truncated(&self, what: &str) -> MeshError {
        err(
            self.sc.end(),
            format!("the file is truncated: it ends inside {what}"),
        )
    }

    /// The data of `n` values of type `ty`, binary: the bytes and where they start.
    fn blob(&mut self, n: u64, ty: Ty, what: &str) -> Result<(&'a [u8], u64)> {
        let start = self.sc.loc();
        let len = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(ty.size()))
            .filter(|&len| len <= self.sc.remaining())
            .ok_or_else(|| {
                err(
                    self.sc.end(),
                    format!(
                        "the file is truncated: {what} needs {n} values of {} bytes from {}, \
                         but only {} bytes are left",
                        ty.size(),
                        match start {
                            Location::Byte(b) => format!("byte {b}"),
                            _ => "here".to_owned(),
                        },
                        self.sc.remaining()
                    ),
                )
            })?;
        let data = self
            .sc
            .take_bytes(len)
            .ok_or_else(|| self.truncated(what))?;
        let Location::Byte(at) = start else {
            return Err(err(start, "binary data in an ASCII file"));
        };
        Ok((data, at))
    }

    /// Reads `n` integers of type `ty`, handing each to `f` with where it is.
    fn ints(
        &mut self,
        n: u64,
        ty: Ty,
        what: &str,
        mut f: impl FnMut(i64, Location) -> Result<()>,
    ) -> Result<()> {
        if self.binary {
            let (data, at) = self.blob(n, ty, what)?;
            for (k, chunk) in data.chunks_exact(ty.size()).enumerate() {
                let here = Location::Byte(at + (k * ty.size()) as u64);
                let v = ty.int(chunk).ok_or_else(|| {
                    err(here, format!("{what} must be integers, not of type {ty:?}"))
                })?;
                f(v, here)?;
            }
        } else {
            for _ in 0..n {
                let tok = self.sc.next_token().ok_or_else(|| self.truncated(what))?;
                f(
                    parse_int(tok.text, tok.at, &format!("a value of {what}"))?,
                    tok.at,
                )?;
            }
        }
        Ok(())
    }
}

impl Reader<'_> {
    /// Reads the rest of the file after the DATASET line.
    fn body(&mut self, poly: bool) -> Result<()> {
        let mut cells: Option<(Cells, Location)> = None;
        let mut typed = false;
        while let Some(line) = self.d.sc.next_content_line() {
            let mut f = line.fields();
            let Some(kw) = f.next() else { continue };
            let kw = String::from_utf8_lossy(kw).to_ascii_uppercase();
            match kw.as_str() {
                "POINTS" => {
                    if self.points.is_some() {
                        return Err(err(line.at, "a second POINTS section"));
                    }
                    let n: u64 = f.int("the number of points")?;
                    let ty = Ty::parse(f.word("the data type")?, line.at)?;
                    f.finish("the POINTS line")?;
                    self.read_points(n, ty)?;
                }
                "CELLS" if !poly => {
                    if cells.is_some() {
                        return Err(err(line.at, "a second CELLS section"));
                    }
                    let c = self.read_cells(&line, "CELLS")?;
                    cells = Some((c, line.at));
                }
                "CELL_TYPES" if !poly => {
                    let Some((c, _)) = &cells else {
                        return Err(err(line.at, "CELL_TYPES before CELLS"));
                    };
                    if typed {
                        return Err(err(line.at, "a second CELL_TYPES section"));
                    }
                    let n: u64 = f.int("the number of cell types")?;
                    f.finish("the CELL_TYPES line")?;
                    if usize::try_from(n).ok() != Some(c.len()) {
                        return Err(err(
                            line.at,
                            format!("CELL_TYPES gives {n} types for the {} cells", c.len()),
                        ));
                    }
                    self.read_cell_types(n, c)?;
                    typed = true;
                }
                "POLYGONS" | "VERTICES" | "LINES" | "TRIANGLE_STRIPS" if poly => {
                    let c = self.read_cells(&line, &kw)?;
                    self.poly_cells(&kw, &c);
                }
                "FIELD" => self.skip_field(&line)?,
                "METADATA" => self.skip_metadata(),
                "POINT_DATA" | "CELL_DATA" => break,
                _ => {
                    let hint = if parse_any_real(kw.as_bytes(), line.at, "").is_ok() {
                        " (does the count before it match its data?)"
                    } else {
                        ""
                    };
                    return Err(err(
                        line.at,
                        format!(
                            "expected a {} keyword, found {}{hint}",
                            if poly {
                                "POLYDATA"
                            } else {
                                "UNSTRUCTURED_GRID"
                            },
                            show(kw.as_bytes())
                        ),
                    ));
                }
            }
        }
        if self.points.is_none() {
            return Err(err(Location::File, "no POINTS section"));
        }
        if let (Some((_, at)), false) = (&cells, typed) {
            return Err(err(*at, "CELLS without a CELL_TYPES section"));
        }
        Ok(())
    }

    fn read_points(&mut self, n: u64, ty: Ty) -> Result<()> {
        let count = n
            .checked_mul(3)
            .ok_or_else(|| err(self.d.sc.loc(), "too many points"))?;
        let min = if self.d.binary { 3 * ty.size() } else { 6 };
        self.b
            .reserve_nodes(capacity(n, self.d.sc.remaining(), min));
        if self.d.binary {
            let (data, at) = self.d.blob(count, ty, "POINTS")?;
            let size = ty.size();
            for (i, chunk) in data.chunks_exact(3 * size).enumerate() {
                let mut c = [0f32; 3];
                for (k, v) in c.iter_mut().enumerate() {
                    let off = (3 * i + k) * size;
                    let raw = chunk.get(k * size..(k + 1) * size).unwrap_or_default();
                    *v = self.b.scaled(ty.real(raw)).ok_or_else(|| {
                        err(
                            Location::Byte(at + off as u64),
                            format!(
                                "coordinate {} of point {i} is not finite (as an f32 in metres)",
                                k
                            ),
                        )
                    })?;
                }
                self.b
                    .add_node(i as u64, Vec3::from_array(c), Location::Byte(at))?;
            }
        } else {
            for i in 0..n {
                let mut c = [0f32; 3];
                for v in &mut c {
                    let tok = self
                        .d
                        .sc
                        .next_token()
                        .ok_or_else(|| self.d.truncated("POINTS"))?;
                    *v = parse_coord(tok.text, tok.at, self.b.scale(), "a point coordinate")?;
                }
                self.b.add_node(i, Vec3::from_array(c), self.d.sc.loc())?;
            }
        }
        self.points = Some(self.b.node_count());
        Ok(())
    }

    /// A point index, checked against the point count.
    fn point_index(points: usize, v: i64, at: Location, what: &str) -> Result<u32> {
        usize::try_from(v)
            .ok()
            .filter(|&i| i < points)
            .and_then(|i| u32::try_from(i).ok())
            .ok_or_else(|| {
                err(
                    at,
                    format!(
                        "{what} refers to point {v}, but POINTS holds {points} points (0 to {})",
                        points as i64 - 1
                    ),
                )
            })
    }

    /// Reads a cell section (`CELLS`, `POLYGONS`, ...) from its header line on, in
    /// either layout.
    fn read_cells(&mut self, line: &Line<'_>, kw: &str) -> Result<Cells> {
        let Some(points) = self.points else {
            return Err(err(line.at, format!("{kw} before POINTS")));
        };
        let mut f = line.fields();
        f.next();
        let n: u64 = f.int("the number of cells")?;
        let size: u64 = f.int("the size of the cell list")?;
        f.finish(&format!("the {kw} line"))?;
        let next_is_offsets = self.d.sc.peek_token().is_some_and(|t| t.is("OFFSETS"));
        let min = if self.d.binary { 4 } else { 2 };
        let mut cells = Cells {
            offsets: Vec::with_capacity(capacity(n, self.d.sc.remaining(), min).saturating_add(1)),
            conn: Vec::with_capacity(capacity(size, self.d.sc.remaining(), min)),
        };
        cells.offsets.push(0);
        if next_is_offsets {
            // VTK 5.1: OFFSETS then CONNECTIVITY.
            let offsets_ty = self.array_header("OFFSETS")?;
            let mut last = 0i64;
            let mut k = 0u64;
            let offsets = &mut cells.offsets;
            self.d.ints(n, offsets_ty, "OFFSETS", |v, at| {
                let ok = if k == 0 { v == 0 } else { v >= last && (v as u64) <= size };
                if !ok {
                    return Err(err(
                        at,
                        format!(
                            "offset {k} is {v}: offsets must start at 0 and not decrease or pass {size}"
                        ),
                    ));
                }
                if k > 0 {
                    offsets.push(v as usize);
                }
                last = v;
                k += 1;
                Ok(())
            })?;
            if n > 0 && last as u64 != size {
                return Err(err(
                    line.at,
                    format!(
                        "the last offset is {last}, but {kw} gives {size} connectivity entries"
                    ),
                ));
            }
            let conn_ty = self.array_header("CONNECTIVITY")?;
            let conn = &mut cells.conn;
            self.d.ints(size, conn_ty, "CONNECTIVITY", |v, at| {
                conn.push(Self::point_index(points, v, at, "a cell")?);
                Ok(())
            })?;
        } else {
            // Classic: `k i0 … ik-1` per cell, `size` integers in all.
            let mut left = 0u64;
            let mut count = 0u64;
            let Cells { offsets, conn } = &mut cells;
            self.d.ints(size, Ty::I32, kw, |v, at| {
                if left == 0 {
                    if count == n {
                        return Err(err(
                            at,
                            format!("{kw} holds more than the {n} cells its header gives"),
                        ));
                    }
                    left = u64::try_from(v)
                        .ok()
                        .filter(|&k| k > 0)
                        .ok_or_else(|| err(at, format!("cell {count} has {v} points")))?;
                    count += 1;
                } else {
                    conn.push(Self::point_index(
                        points,
                        v,
                        at,
                        &format!("cell {}", count - 1),
                    )?);
                    left -= 1;
                    if left == 0 {
                        offsets.push(conn.len());
                    }
                }
                Ok(())
            })?;
            if left != 0 || count != n {
                return Err(err(
                    line.at,
                    format!(
                        "{kw} gives {n} cells in {size} values, but the values hold {}",
                        if left != 0 {
                            format!("{count} (the last one cut short)")
                        } else {
                            count.to_string()
                        }
                    ),
                ));
            }
        }
        Ok(cells)
    }

    /// An `OFFSETS type` or `CONNECTIVITY type` line; the type.
    fn array_header(&mut self, kw: &str) -> Result<Ty> {
        let Some(line) = self.d.sc.next_content_line() else {
            return Err(self.d.truncated(&format!("the cells (no {kw} array)")));
        };
        let mut f = line.fields();
        let head = f.word(kw)?;
        if !head.eq_ignore_ascii_case(kw.as_bytes()) {
            return Err(err(line.at, format!("expected {kw}, found {}", show(head))));
        }
        let ty = Ty::parse(f.word("the data type")?, line.at)?;
        f.finish(&format!("the {kw} line"))?;
        Ok(ty)
    }

    fn read_cell_types(&mut self, n: u64, cells: &Cells) -> Result<()> {
        let mut i = 0usize;
        let b = &mut self.b;
        self.d.ints(n, Ty::I32, "CELL_TYPES", |t, at| {
            let cell = cells.cell(i);
            match (t, cell) {
                (10, &[p, q, r, s]) => b.tets.push([p, q, r, s]),
                (5, &[p, q, r]) => b.triangles.push([p, q, r]),
                (12, _) if cell.len() == 8 => split_cell(Shape::Hex, cell, &mut b.tets),
                (13, _) if cell.len() == 6 => {
                    split_cell(Shape::Wedge, &vtk_wedge(cell), &mut b.tets);
                }
                (14, _) if cell.len() == 5 => split_cell(Shape::Pyramid, cell, &mut b.tets),
                (12..=14, _) => {
                    return Err(err(
                        at,
                        format!(
                            "cell {i} is a {} (type {t}) but has {} points",
                            vtk_type_name(i128::from(t)),
                            cell.len()
                        ),
                    ))
                }
                (10 | 5, _) => {
                    return Err(err(
                        at,
                        format!(
                            "cell {i} is a {} (type {t}) but has {} points",
                            if t == 10 { "tetra" } else { "triangle" },
                            cell.len()
                        ),
                    ))
                }
                _ => b.skip(&vtk_type_name(i128::from(t))),
            }
            i += 1;
            Ok(())
        })
    }

    /// Keeps a polydata cell section's polygons as triangles and counts the rest.
    fn poly_cells(&mut self, kw: &str, cells: &Cells) {
        for i in 0..cells.len() {
            let c = cells.cell(i);
            match kw {
                "POLYGONS" => match c {
                    [first, rest @ ..] if rest.len() >= 2 => {
                        for w in rest.windows(2) {
                            if let [p, q] = *w {
                                self.b.triangles.push([*first, p, q]);
                            }
                        }
                    }
                    _ => self.b.skip("degenerate_polygon"),
                },
                "VERTICES" => self.b.skip(if c.len() == 1 {
                    "point1"
                } else {
                    "poly_vertex"
                }),
                "LINES" => self.b.skip(if c.len() == 2 { "line2" } else { "polyline" }),
                _ => self.b.skip("triangle_strip"),
            }
        }
    }

    /// Skips a `FIELD name n` block: `n` arrays `name components tuples type` with
    /// their values (each possibly followed by a METADATA block).
    fn skip_field(&mut self, line: &Line<'_>) -> Result<()> {
        let mut f = line.fields();
        f.next();
        f.word("the field name")?;
        let n: u64 = f.int("the number of arrays")?;
        f.finish("the FIELD line")?;
        for _ in 0..n {
            let Some(a) = self.d.sc.next_content_line() else {
                return Err(self.d.truncated("a FIELD block"));
            };
            let mut f = a.fields();
            f.word("the array name")?;
            let comps: u64 = f.int("the number of components")?;
            let tuples: u64 = f.int("the number of tuples")?;
            let ty = Ty::parse(f.word("the data type")?, a.at)?;
            f.finish("a FIELD array line")?;
            let count = comps
                .checked_mul(tuples)
                .ok_or_else(|| err(a.at, "a FIELD array too large"))?;
            if self.d.binary {
                self.d.blob(count, ty, "a FIELD array")?;
            } else {
                for _ in 0..count {
                    let tok = self
                        .d
                        .sc
                        .next_token()
                        .ok_or_else(|| self.d.truncated("a FIELD array"))?;
                    parse_any_real(tok.text, tok.at, "a FIELD value")?;
                }
            }
            if self.d.sc.peek_token().is_some_and(|t| t.is("METADATA")) {
                self.d.sc.next_content_line();
                self.skip_metadata();
            }
        }
        Ok(())
    }

    /// Skips the lines of a METADATA block, up to a blank line.
    fn skip_metadata(&mut self) {
        while let Some(l) = self.d.sc.next_line() {
            if l.text.trim_ascii().is_empty() {
                break;
            }
        }
    }
}
