//! VTK XML files: `.vtu` unstructured grids and `.vtp` polydata.
//!
//! # What is read
//! - The root `<VTKFile type="UnstructuredGrid">` (for [`parse_vtu`]) or
//!   `type="PolyData"` (for [`parse_vtp`]), with `byte_order` `LittleEndian`
//!   (the default) or `BigEndian`, `header_type` `UInt32` (the default) or `UInt64`,
//!   and `compressor` absent or `vtkZLibDataCompressor`.
//! - Every `<Piece>`: its `NumberOfPoints`, the `<DataArray>` of `<Points>` (which
//!   must have `NumberOfComponents="3"`), and its cells. Pieces are read one after
//!   the other; the point indices of a piece's cells count from its own first point
//!   and are offset by the points of the pieces before it.
//! - Unstructured grids: `<Cells>` with the arrays named `connectivity`, `offsets`
//!   (the end of each cell's run in `connectivity`) and `types`, `NumberOfCells` of
//!   each. Type 10 (tetra) becomes a tet and type 5 (triangle) a triangle; type 9
//!   (quad) becomes two triangles, and types 12 (hexahedron), 13 (wedge) and 14
//!   (pyramid) are split into 6, 3 and 2 tets along diagonals chosen from the node
//!   indices so that neighbouring cells conform and the tets of a cell wound as VTK
//!   winds it are positive (see [`split`](super::split) — the same split as the
//!   legacy and Gmsh readers use). Every other type is skipped and counted under a
//!   name such as `line2`, `voxel`, `tet10` or `vtk_typeN`.
//! - Polydata: `<Polys>` (`connectivity` and `offsets`) become triangles; a polygon
//!   with more than three points is split into a fan around its first point, one with
//!   fewer is skipped as `degenerate_polygon`. `<Strips>` become triangles too (every
//!   second one flipped, so that all keep the strip's winding). `<Verts>` and
//!   `<Lines>` are skipped and counted per cell as `point1`/`poly_vertex` and
//!   `line2`/`polyline`.
//! - `<PointData>`, `<CellData>`, `<FieldData>` and any other element are ignored.
//!
//! # Data arrays
//! A `<DataArray>` has a `type` (`Float32`, `Float64`, `Int8` … `Int64`, `UInt8` …
//! `UInt64`) and a `format`:
//!
//! - `ascii`: the values as text, separated by white space.
//! - `binary`: base64 text. Uncompressed, it decodes to a header (one integer of the
//!   `header_type`: the byte count of the data) and the data. With the zlib
//!   compressor the header is `[nblocks, blocksize, last_blocksize, csize₁ …
//!   csizeₙ]` and the `n` zlib streams follow, each inflating to `blocksize` bytes
//!   but the last (`last_blocksize`, or `blocksize` when that is 0). VTK encodes the
//!   header and the data as separate base64 runs (each padded with `=`); the text is
//!   decoded run by run, so one run or several both read.
//! - `appended`: the data is in the file's `<AppendedData encoding="raw"|"base64">`
//!   after its `_`, at the array's `offset` (bytes from the `_`, or base64 characters
//!   for `base64`), laid out as for `binary` (a raw header and raw data for `raw`).
//!
//! Numbers are in the file's `byte_order`; integer arrays (the cells) must be of an
//! integer type; points of any type are read as `f64`, scaled, and rounded once to
//! `f32` (so `Float32` points read back bit for bit at scale 1).
//!
//! # Errors
//! Errors are located at the line of the element they concern (`<DataArray
//! Name="connectivity">: value 12 at index 7 is past the 8 points of the piece`), and
//! for appended raw data at the byte offset into the file.

use super::build::MeshBuilder;
use super::split::{split_cell, split_quad, vtk_wedge, Shape};
use super::text::{err, show, Result};
use super::write::check;
use super::{ImportOptions, Location, MeshError, MeshFile};
use crate::geometry::{TetMesh, TriMesh};
use base64::Engine;
use glam::Vec3;
use quick_xml::events::{BytesStart, Event};
use std::borrow::Cow;
use std::io::{self, Read, Write};

/// Reads a VTK XML unstructured grid (`.vtu`; see the [module docs](self)).
///
/// # Errors
/// A [`MeshError`] at the line of the element (or the byte of appended raw data)
/// that is malformed: XML that does not parse, a root that is not an
/// `UnstructuredGrid` `VTKFile`, an unsupported type, format, byte order, header
/// type or compressor, base64 or zlib data that does not decode, sizes that disagree
/// with the data, a missing array, a point array without 3 components, a non-finite
/// coordinate, an offset out of order or a point index past the piece's points.
pub fn parse_vtu(bytes: &[u8], opts: &ImportOptions) -> std::result::Result<MeshFile, MeshError> {
    parse(bytes, opts, Kind::Grid)
}

/// Reads a VTK XML polydata file (`.vtp`; see the [module docs](self)).
///
/// # Errors
/// As [`parse_vtu`], with a root of type `PolyData`.
pub fn parse_vtp(bytes: &[u8], opts: &ImportOptions) -> std::result::Result<MeshFile, MeshError> {
    parse(bytes, opts, Kind::Poly)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Grid,
    Poly,
}

/// A `DataArray` scalar type.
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
    fn parse(name: &[u8]) -> Option<Self> {
        Some(match name {
            b"Float32" => Self::F32,
            b"Float64" => Self::F64,
            b"Int8" | b"Char" => Self::I8,
            b"UInt8" | b"UChar" => Self::U8,
            b"Int16" => Self::I16,
            b"UInt16" => Self::U16,
            b"Int32" => Self::I32,
            b"UInt32" => Self::U32,
            b"Int64" => Self::I64,
            b"UInt64" => Self::U64,
            _ => return None,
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

    fn is_int(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }
}

/// A value decoded from binary data.
#[derive(Clone, Copy, Debug)]
enum Num {
    Real(f64),
    Int(i128),
}

/// Decodes one value of `ty` from `b` (`ty.size()` bytes).
fn decode(ty: Ty, b: &[u8], big: bool) -> Num {
    let mut a = [0u8; 8];
    let n = ty.size().min(b.len());
    a[..n].copy_from_slice(&b[..n]);
    if big {
        a[..n].reverse();
    }
    let u = u64::from_le_bytes(a);
    match ty {
        Ty::F32 => Num::Real(f64::from(f32::from_bits(u as u32))),
        Ty::F64 => Num::Real(f64::from_bits(u)),
        Ty::I8 => Num::Int(i128::from(u as u8 as i8)),
        Ty::I16 => Num::Int(i128::from(u as u16 as i16)),
        Ty::I32 => Num::Int(i128::from(u as u32 as i32)),
        Ty::I64 => Num::Int(i128::from(u as i64)),
        Ty::U8 | Ty::U16 | Ty::U32 | Ty::U64 => Num::Int(i128::from(u)),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary,
    Appended,
}

/// The file-wide settings of the root element.
#[derive(Clone, Copy, Debug)]
struct Settings {
    big: bool,
    header64: bool,
    zlib: bool,
}

/// A `<DataArray>` as found, before its values are decoded.
#[derive(Debug)]
struct Array {
    /// The `Name` attribute (empty if none).
    name: String,
    ty: Ty,
    components: usize,
    format: Format,
    /// The `offset` attribute (appended arrays).
    offset: Option<u64>,
    /// The element's text (ascii and binary arrays).
    text: Vec<u8>,
    /// Byte offset of the start tag in the file.
    at: usize,
}

/// A `<Piece>` as found.
#[derive(Debug, Default)]
struct Piece {
    points: u64,
    /// Cell counts by section (`Cells`, `Polys`, ...), as the attributes give them.
    counts: Vec<(String, u64)>,
    /// Arrays by section (`Points`, `Cells`, `Polys`, `Verts`, `Lines`, `Strips`).
    arrays: Vec<(String, Array)>,
    at: usize,
}

/// The appended data block.
struct Appended<'a> {
    /// The bytes after the `_`.
    data: &'a [u8],
    /// Where they start in the file.
    start: usize,
    base64: bool,
}

/// The line (from 1) holding byte `off` of `bytes`.
fn line_of(bytes: &[u8], off: usize) -> Location {
    let end = off.min(bytes.len());
    Location::Line(bytes[..end].iter().filter(|&&b| b == b'\n').count() + 1)
}

/// The attributes of a tag as (name, value) pairs.
fn attributes(e: &BytesStart<'_>, at: Location) -> Result<Vec<(Vec<u8>, Vec<u8>)>> {
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|x| {
            err(
                at,
                format!(
                    "<{}>: bad attribute: {x}",
                    String::from_utf8_lossy(e.name().as_ref())
                ),
            )
        })?;
        out.push((a.key.as_ref().to_vec(), a.value.into_owned()));
    }
    Ok(out)
}

fn attr<'a>(attrs: &'a [(Vec<u8>, Vec<u8>)], key: &str) -> Option<&'a [u8]> {
    attrs
        .iter()
        .find(|(k, _)| k.as_slice() == key.as_bytes())
        .map(|(_, v)| v.as_slice())
}

/// An attribute that must be a whole number, if present.
fn int_attr(
    attrs: &[(Vec<u8>, Vec<u8>)],
    key: &str,
    tag: &str,
    at: Location,
) -> Result<Option<u64>> {
    attr(attrs, key)
        .map(|v| {
            std::str::from_utf8(v)
                .ok()
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| {
                    err(
                        at,
                        format!("<{tag}>: {key}={} is not a whole number", show(v)),
                    )
                })
        })
        .transpose()
}

/// Splits off the appended data: the XML before `<AppendedData` and the block.
fn split_appended(bytes: &[u8]) -> Result<(&[u8], Option<Appended<'_>>)> {
    let tag = b"<AppendedData";
    let Some(pos) = bytes.windows(tag.len()).position(|w| w == tag) else {
        return Ok((bytes, None));
    };
    let at = line_of(bytes, pos);
    let Some(gt) = bytes[pos..]
        .iter()
        .position(|&b| b == b'>')
        .map(|g| pos + g)
    else {
        return Err(err(at, "<AppendedData>: the tag is not closed"));
    };
    let mut r = quick_xml::Reader::from_reader(&bytes[pos..=gt]);
    let encoding = match r.read_event() {
        Ok(Event::Start(e) | Event::Empty(e)) => {
            let attrs = attributes(&e, at)?;
            attr(&attrs, "encoding").map(<[u8]>::to_vec)
        }
        _ => return Err(err(at, "<AppendedData>: malformed tag")),
    };
    let base64 = match encoding.as_deref() {
        Some(b"raw") => false,
        Some(b"base64") => true,
        other => {
            return Err(err(
                at,
                format!(
                    "<AppendedData>: encoding={} (expected \"raw\" or \"base64\")",
                    other.map_or_else(|| "(none)".to_owned(), show)
                ),
            ))
        }
    };
    let rest = &bytes[gt + 1..];
    let Some(us) = rest.iter().position(|&b| !b.is_ascii_whitespace()) else {
        return Err(err(at, "<AppendedData>: no `_` before the data"));
    };
    if rest[us] != b'_' {
        return Err(err(at, "<AppendedData>: the data must start with `_`"));
    }
    let start = gt + 1 + us + 1;
    let mut data = &bytes[start..];
    if base64 {
        let close = b"</AppendedData";
        if let Some(end) = data.windows(close.len()).position(|w| w == close) {
            data = &data[..end];
        }
    }
    Ok((
        &bytes[..pos],
        Some(Appended {
            data,
            start,
            base64,
        }),
    ))
}

/// Decodes base64 text run by run (a run ends at its `=` padding), ignoring white
/// space.
fn base64_runs(text: &[u8], what: &str, at: Location) -> Result<Vec<u8>> {
    let clean: Vec<u8> = text
        .iter()
        .copied()
        .filter(|b| !b.is_ascii_whitespace())
        .collect();
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    let mut start = 0;
    let mut i = 0;
    while i < clean.len() {
        if clean[i] == b'=' {
            while i < clean.len() && clean[i] == b'=' {
                i += 1;
            }
            decode_run(&clean[start..i], &mut out, what, at)?;
            start = i;
        } else {
            i += 1;
        }
    }
    decode_run(&clean[start..], &mut out, what, at)?;
    Ok(out)
}

fn decode_run(run: &[u8], out: &mut Vec<u8>, what: &str, at: Location) -> Result<()> {
    if run.is_empty() {
        return Ok(());
    }
    base64::engine::general_purpose::STANDARD
        .decode_vec(run, out)
        .map_err(|e| err(at, format!("{what}: bad base64 data ({e})")))
}

/// Everything needed to decode an array's values.
struct Source<'a, 'b> {
    settings: Settings,
    appended: Option<&'b Appended<'a>>,
    /// The offsets of every appended array, sorted (to find where a base64 one ends).
    offsets: &'b [u64],
    file: &'a [u8],
}

impl Source<'_, '_> {
    fn header_size(&self) -> usize {
        if self.settings.header64 {
            8
        } else {
            4
        }
    }

    /// Reads header integer `k` from `bytes`.
    fn header_int(&self, bytes: &[u8], k: usize) -> Option<u64> {
        let h = self.header_size();
        let b = bytes.get(k * h..(k + 1) * h)?;
        let ty = if self.settings.header64 {
            Ty::U64
        } else {
            Ty::U32
        };
        match decode(ty, b, self.settings.big) {
            Num::Int(v) => u64::try_from(v).ok(),
            Num::Real(_) => None,
        }
    }

    /// Takes a header and its data from `bytes` (decoded base64 or raw appended
    /// data from the array's offset on); the data, inflated.
    fn unpack(&self, bytes: &[u8], what: &str, at: Location) -> Result<Vec<u8>> {
        let h = self.header_size();
        let short = |need: u64| {
            err(
                at,
                format!(
                    "{what}: the data is cut short: {need} bytes needed, {} present",
                    bytes.len()
                ),
            )
        };
        if !self.settings.zlib {
            let n = self.header_int(bytes, 0).ok_or_else(|| short(h as u64))?;
            let end = usize::try_from(n)
                .ok()
                .and_then(|n| n.checked_add(h))
                .filter(|&e| e <= bytes.len())
                .ok_or_else(|| short(n.saturating_add(h as u64)))?;
            return Ok(bytes[h..end].to_vec());
        }
        let nblocks = self
            .header_int(bytes, 0)
            .ok_or_else(|| short(3 * h as u64))?;
        let block = self
            .header_int(bytes, 1)
            .ok_or_else(|| short(3 * h as u64))?;
        let last = self
            .header_int(bytes, 2)
            .ok_or_else(|| short(3 * h as u64))?;
        let head_len = usize::try_from(nblocks)
            .ok()
            .and_then(|n| n.checked_add(3))
            .and_then(|n| n.checked_mul(h))
            .filter(|&l| l <= bytes.len())
            .ok_or_else(|| short(nblocks.saturating_add(3).saturating_mul(h as u64)))?;
        let mut out = Vec::new();
        let mut pos = head_len;
        for k in 0..nblocks as usize {
            let csize = self.header_int(bytes, 3 + k).unwrap_or(0);
            let end = usize::try_from(csize)
                .ok()
                .and_then(|c| c.checked_add(pos))
                .filter(|&e| e <= bytes.len())
                .ok_or_else(|| {
                    err(
                        at,
                        format!(
                            "{what}: compressed block {k} of {nblocks} is {csize} bytes, \
                             but only {} bytes are left",
                            bytes.len() - pos
                        ),
                    )
                })?;
            let want = if k + 1 == nblocks as usize && last != 0 {
                last
            } else {
                block
            };
            let mut d = flate2::read::ZlibDecoder::new(&bytes[pos..end]);
            let before = out.len();
            d.by_ref()
                .take(want.saturating_add(1))
                .read_to_end(&mut out)
                .map_err(|e| {
                    err(
                        at,
                        format!("{what}: compressed block {k} does not inflate ({e})"),
                    )
                })?;
            let got = (out.len() - before) as u64;
            if got != want {
                return Err(err(
                    at,
                    format!(
                        "{what}: compressed block {k} inflates to {}{got} bytes, \
                         the header gives {want}",
                        if got > want { "more than " } else { "" }
                    ),
                ));
            }
            pos = end;
        }
        Ok(out)
    }

    /// The values of `a`, `count` of them.
    fn values(&self, a: &Array, count: u64, what: &str) -> Result<Vec<Num>> {
        let at = line_of(self.file, a.at);
        let bytes = match a.format {
            Format::Ascii => return ascii_values(a, count, what, at),
            Format::Binary => {
                let raw = base64_runs(&a.text, what, at)?;
                self.unpack(&raw, what, at)?
            }
            Format::Appended => {
                let Some(app) = self.appended else {
                    return Err(err(
                        at,
                        format!("{what}: format=\"appended\" but the file has no <AppendedData>"),
                    ));
                };
                let Some(off) = a.offset else {
                    return Err(err(
                        at,
                        format!("{what}: an appended array needs an offset"),
                    ));
                };
                let start = usize::try_from(off)
                    .ok()
                    .filter(|&o| o <= app.data.len())
                    .ok_or_else(|| {
                        err(
                            at,
                            format!(
                                "{what}: offset=\"{off}\" is past the end of the appended data \
                                 ({} bytes)",
                                app.data.len()
                            ),
                        )
                    })?;
                if app.base64 {
                    let end = self
                        .offsets
                        .iter()
                        .find(|&&o| o > off)
                        .and_then(|&o| usize::try_from(o).ok())
                        .map_or(app.data.len(), |o| o.min(app.data.len()));
                    let raw = base64_runs(&app.data[start..end], what, at)?;
                    self.unpack(&raw, what, at)?
                } else {
                    let at = Location::Byte((app.start + start) as u64);
                    self.unpack(&app.data[start..], what, at)?
                }
            }
        };
        let size = a.ty.size();
        let expected = usize::try_from(count)
            .ok()
            .and_then(|c| c.checked_mul(size));
        if expected != Some(bytes.len()) {
            return Err(err(
                at,
                format!(
                    "{what}: {} bytes of data, but {count} values of type {:?} need {}",
                    bytes.len(),
                    a.ty,
                    count.saturating_mul(size as u64)
                ),
            ));
        }
        Ok(bytes
            .chunks_exact(size)
            .map(|c| decode(a.ty, c, self.settings.big))
            .collect())
    }
}

fn ascii_values(a: &Array, count: u64, what: &str, at: Location) -> Result<Vec<Num>> {
    let mut out = Vec::new();
    for (k, tok) in a
        .text
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .enumerate()
    {
        if k as u64 >= count {
            return Err(err(
                at,
                format!("{what}: more than the {count} values expected"),
            ));
        }
        let s = std::str::from_utf8(tok).ok();
        let v = if a.ty.is_int() {
            s.and_then(|s| s.parse::<i128>().ok()).map(Num::Int)
        } else {
            s.and_then(|s| s.parse::<f64>().ok()).map(Num::Real)
        };
        out.push(v.ok_or_else(|| {
            err(
                at,
                format!(
                    "{what}: value {k} is {}, not a {:?} number",
                    show(tok),
                    a.ty
                ),
            )
        })?);
    }
    if out.len() as u64 != count {
        return Err(err(
            at,
            format!("{what}: {} values, but {count} expected", out.len()),
        ));
    }
    Ok(out)
}

/// The XML part read: settings, pieces.
fn scan(xml: &[u8], kind: Kind) -> Result<(Settings, Vec<Piece>)> {
    let mut r = quick_xml::Reader::from_reader(xml);
    let mut stack: Vec<Vec<u8>> = Vec::new();
    let mut settings = None;
    let mut pieces: Vec<Piece> = Vec::new();
    let mut current: Option<(String, Array)> = None;
    let (want, section_tag) = match kind {
        Kind::Grid => ("UnstructuredGrid", &b"UnstructuredGrid"[..]),
        Kind::Poly => ("PolyData", &b"PolyData"[..]),
    };
    loop {
        let pos = usize::try_from(r.buffer_position()).unwrap_or(usize::MAX);
        let ev = r.read_event().map_err(|e| {
            let p = usize::try_from(r.error_position()).unwrap_or(pos);
            err(line_of(xml, p), format!("malformed XML: {e}"))
        })?;
        let at = line_of(xml, pos);
        let (e, empty) = match ev {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                if stack.len() == 5 {
                    finish_array(&mut current, &mut pieces);
                }
                stack.pop();
                continue;
            }
            // Only the array's own text (not that of elements inside it, such as
            // VTK's <InformationKey>).
            Event::Text(t) => {
                if let (Some((_, a)), 5) = (current.as_mut(), stack.len()) {
                    a.text.extend_from_slice(&t);
                }
                continue;
            }
            Event::CData(t) => {
                if let (Some((_, a)), 5) = (current.as_mut(), stack.len()) {
                    a.text.extend_from_slice(&t);
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = e.name().as_ref().to_vec();
        let attrs = attributes(&e, at)?;
        let parent = stack.last().map(Vec::as_slice);
        match (name.as_slice(), stack.len()) {
            (b"VTKFile", 0) => settings = Some(root(&attrs, want, at)?),
            (_, 0) => {
                return Err(err(
                    at,
                    format!(
                        "the root element is <{}>, not <VTKFile>",
                        String::from_utf8_lossy(&name)
                    ),
                ))
            }
            (b"Piece", 2) if parent == Some(section_tag) => {
                let mut p = Piece {
                    at: pos,
                    ..Piece::default()
                };
                p.points = int_attr(&attrs, "NumberOfPoints", "Piece", at)?.unwrap_or(0);
                for key in [
                    "NumberOfCells",
                    "NumberOfPolys",
                    "NumberOfVerts",
                    "NumberOfLines",
                    "NumberOfStrips",
                ] {
                    if let Some(n) = int_attr(&attrs, key, "Piece", at)? {
                        p.counts.push((key["NumberOf".len()..].to_owned(), n));
                    }
                }
                pieces.push(p);
            }
            (b"DataArray", 4) => {
                let section = String::from_utf8_lossy(parent.unwrap_or_default()).into_owned();
                if matches!(
                    section.as_str(),
                    "Points" | "Cells" | "Polys" | "Verts" | "Lines" | "Strips"
                ) && !pieces.is_empty()
                {
                    current = Some((section, data_array(&attrs, at, pos)?));
                    if empty {
                        finish_array(&mut current, &mut pieces);
                    }
                }
            }
            _ => {}
        }
        if !empty {
            stack.push(name);
        }
    }
    let Some(settings) = settings else {
        return Err(err(Location::File, "no <VTKFile> element"));
    };
    Ok((settings, pieces))
}

fn finish_array(current: &mut Option<(String, Array)>, pieces: &mut [Piece]) {
    if let (Some(a), Some(p)) = (current.take(), pieces.last_mut()) {
        p.arrays.push(a);
    }
}

/// The settings of the `<VTKFile>` element, checking its type.
fn root(attrs: &[(Vec<u8>, Vec<u8>)], want: &str, at: Location) -> Result<Settings> {
    let ty = attr(attrs, "type").unwrap_or_default();
    if ty != want.as_bytes() {
        return Err(err(
            at,
            format!("<VTKFile>: type={} (expected \"{want}\")", show(ty)),
        ));
    }
    let big = match attr(attrs, "byte_order") {
        None | Some(b"LittleEndian") => false,
        Some(b"BigEndian") => true,
        Some(v) => {
            return Err(err(
                at,
                format!(
                    "<VTKFile>: byte_order={} (expected LittleEndian or BigEndian)",
                    show(v)
                ),
            ))
        }
    };
    let header64 = match attr(attrs, "header_type") {
        None | Some(b"UInt32") => false,
        Some(b"UInt64") => true,
        Some(v) => {
            return Err(err(
                at,
                format!(
                    "<VTKFile>: header_type={} (expected UInt32 or UInt64)",
                    show(v)
                ),
            ))
        }
    };
    let zlib = match attr(attrs, "compressor") {
        None | Some(b"") => false,
        Some(b"vtkZLibDataCompressor") => true,
        Some(v) => {
            return Err(err(
                at,
                format!(
                    "<VTKFile>: compressor={} is not supported (only vtkZLibDataCompressor)",
                    show(v)
                ),
            ))
        }
    };
    Ok(Settings {
        big,
        header64,
        zlib,
    })
}

/// A `<DataArray>`'s attributes.
fn data_array(attrs: &[(Vec<u8>, Vec<u8>)], at: Location, pos: usize) -> Result<Array> {
    let name = String::from_utf8_lossy(attr(attrs, "Name").unwrap_or_default()).into_owned();
    let tag = if name.is_empty() {
        "DataArray".to_owned()
    } else {
        format!("DataArray Name=\"{name}\"")
    };
    let ty_name = attr(attrs, "type").unwrap_or_default();
    let ty = Ty::parse(ty_name).ok_or_else(|| {
        err(
            at,
            format!("<{tag}>: type={} is not a VTK scalar type", show(ty_name)),
        )
    })?;
    let components = int_attr(attrs, "NumberOfComponents", &tag, at)?.unwrap_or(1);
    let format = match attr(attrs, "format") {
        Some(b"ascii") => Format::Ascii,
        Some(b"binary") => Format::Binary,
        Some(b"appended") => Format::Appended,
        v => {
            return Err(err(
                at,
                format!(
                    "<{tag}>: format={} (expected ascii, binary or appended)",
                    v.map_or_else(|| "(none)".to_owned(), show)
                ),
            ))
        }
    };
    Ok(Array {
        name,
        ty,
        components: usize::try_from(components).unwrap_or(usize::MAX),
        format,
        offset: int_attr(attrs, "offset", &tag, at)?,
        text: Vec::new(),
        at: pos,
    })
}

fn tag_of(a: &Array) -> String {
    if a.name.is_empty() {
        "<DataArray>".to_owned()
    } else {
        format!("<DataArray Name=\"{}\">", a.name)
    }
}

/// Cells of one section as read: point indices (already offset to the whole mesh)
/// and the end of each cell's run.
struct Cells {
    ends: Vec<usize>,
    conn: Vec<u32>,
}

impl Cells {
    fn cell(&self, i: usize) -> &[u32] {
        let start = if i == 0 {
            0
        } else {
            self.ends.get(i - 1).copied().unwrap_or(0)
        };
        let end = self.ends.get(i).copied().unwrap_or(start);
        self.conn.get(start..end).unwrap_or_default()
    }
}

fn parse(bytes: &[u8], opts: &ImportOptions, kind: Kind) -> Result<MeshFile> {
    let mut b = MeshBuilder::new(opts)?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(err(Location::File, "the file is empty"));
    }
    let (xml, appended) = split_appended(bytes)?;
    let (settings, pieces) = scan(xml, kind)?;
    if pieces.is_empty() {
        return Err(err(Location::File, "no <Piece> element"));
    }
    let mut offsets: Vec<u64> = pieces
        .iter()
        .flat_map(|p| p.arrays.iter())
        .filter(|(_, a)| a.format == Format::Appended)
        .filter_map(|(_, a)| a.offset)
        .collect();
    offsets.sort_unstable();
    let src = Source {
        settings,
        appended: appended.as_ref(),
        offsets: &offsets,
        file: bytes,
    };
    for piece in &pieces {
        read_piece(&src, piece, kind, &mut b)?;
    }
    Ok(b.finish())
}

fn read_piece(src: &Source<'_, '_>, piece: &Piece, kind: Kind, b: &mut MeshBuilder) -> Result<()> {
    let at = line_of(src.file, piece.at);
    let base = b.node_count();
    let n = piece.points;
    if n > 0 {
        let Some((_, a)) = piece.arrays.iter().find(|(s, _)| s == "Points") else {
            return Err(err(
                at,
                format!("<Piece> has {n} points but no <Points> array"),
            ));
        };
        let tag = tag_of(a);
        let a_at = line_of(src.file, a.at);
        if a.components != 3 {
            return Err(err(
                a_at,
                format!(
                    "{tag} in <Points>: NumberOfComponents={}, points need 3",
                    a.components
                ),
            ));
        }
        let count = n
            .checked_mul(3)
            .ok_or_else(|| err(at, "<Piece>: too many points"))?;
        let what = format!("{tag} in <Points>");
        let vals = src.values(a, count, &what)?;
        for (i, c) in vals.chunks_exact(3).enumerate() {
            let mut p = [0f32; 3];
            for (k, v) in c.iter().enumerate() {
                let x = match *v {
                    Num::Real(x) => x,
                    Num::Int(x) => x as f64,
                };
                p[k] = b.scaled(x).ok_or_else(|| {
                    err(
                        a_at,
                        format!(
                            "{what}: coordinate {k} of point {i} is not finite (as an f32 in metres)"
                        ),
                    )
                })?;
            }
            let id = b.node_count() as u64;
            b.add_node(id, Vec3::from_array(p), a_at)?;
        }
    }
    let sections: &[&str] = match kind {
        Kind::Grid => &["Cells"],
        Kind::Poly => &["Verts", "Lines", "Strips", "Polys"],
    };
    for &section in sections {
        let count = piece
            .counts
            .iter()
            .find(|(s, _)| s == section)
            .map_or(0, |(_, c)| *c);
        if count == 0 {
            continue;
        }
        let cells = read_cells(src, piece, section, count, base, n, at)?;
        match section {
            "Cells" => grid_cells(src, piece, &cells, count, b, at)?,
            "Polys" => {
                for i in 0..cells.ends.len() {
                    match cells.cell(i) {
                        [first, rest @ ..] if rest.len() >= 2 => {
                            for w in rest.windows(2) {
                                if let [p, q] = *w {
                                    b.triangles.push([*first, p, q]);
                                }
                            }
                        }
                        _ => b.skip("degenerate_polygon"),
                    }
                }
            }
            "Strips" => {
                for i in 0..cells.ends.len() {
                    let c = cells.cell(i);
                    if c.len() < 3 {
                        b.skip("degenerate_strip");
                    }
                    for (k, w) in c.windows(3).enumerate() {
                        if let [p, q, r] = *w {
                            b.triangles
                                .push(if k % 2 == 0 { [p, q, r] } else { [q, p, r] });
                        }
                    }
                }
            }
            "Verts" => {
                for i in 0..cells.ends.len() {
                    b.skip(if cells.cell(i).len() == 1 {
                        "point1"
                    } else {
                        "poly_vertex"
                    });
                }
            }
            _ => {
                for i in 0..cells.ends.len() {
                    b.skip(if cells.cell(i).len() == 2 {
                        "line2"
                    } else {
                        "polyline"
                    });
                }
            }
        }
    }
    Ok(())
}

/// The array named `name` of `section`, or an error.
fn find<'p>(piece: &'p Piece, section: &str, name: &str, at: Location) -> Result<&'p Array> {
    piece
        .arrays
        .iter()
        .find(|(s, a)| s == section && a.name == name)
        .map(|(_, a)| a)
        .ok_or_else(|| {
            err(
                at,
                format!("<Piece>: <{section}> has no <DataArray Name=\"{name}\">"),
            )
        })
}

/// An integer array's values as integers.
fn ints(src: &Source<'_, '_>, a: &Array, count: u64, what: &str) -> Result<Vec<i128>> {
    let at = line_of(src.file, a.at);
    if !a.ty.is_int() {
        return Err(err(
            at,
            format!("{what}: type {:?} is not an integer type", a.ty),
        ));
    }
    if a.components != 1 {
        return Err(err(
            at,
            format!("{what}: NumberOfComponents={}, expected 1", a.components),
        ));
    }
    Ok(src
        .values(a, count, what)?
        .into_iter()
        .map(|v| match v {
            Num::Int(i) => i,
            Num::Real(x) => x as i128,
        })
        .collect())
}

/// Reads a section's `offsets` and `connectivity`.
fn read_cells(
    src: &Source<'_, '_>,
    piece: &Piece,
    section: &str,
    count: u64,
    base: usize,
    points: u64,
    at: Location,
) -> Result<Cells> {
    let off_a = find(piece, section, "offsets", at)?;
    let conn_a = find(piece, section, "connectivity", at)?;
    let off_tag = tag_of(off_a);
    let off_at = line_of(src.file, off_a.at);
    let offs = ints(src, off_a, count, &off_tag)?;
    let mut ends = Vec::with_capacity(offs.len());
    let mut last = 0i128;
    for (k, &v) in offs.iter().enumerate() {
        if v < last {
            return Err(err(
                off_at,
                format!("{off_tag}: offset {v} at index {k} is below the one before ({last})"),
            ));
        }
        last = v;
        ends.push(usize::try_from(v).unwrap_or(usize::MAX));
    }
    let total = u64::try_from(last).unwrap_or(u64::MAX);
    let conn_tag = tag_of(conn_a);
    let conn_at = line_of(src.file, conn_a.at);
    // The connectivity's length is the last offset; decoding checks it.
    let conn_vals = ints(
        src,
        conn_a,
        total,
        &format!("{conn_tag} (its length is the last offset, {total})"),
    )?;
    let mut conn = Vec::with_capacity(conn_vals.len());
    for (k, &v) in conn_vals.iter().enumerate() {
        let idx = u64::try_from(v)
            .ok()
            .filter(|&i| i < points)
            .and_then(|i| usize::try_from(i).ok())
            .and_then(|i| i.checked_add(base))
            .and_then(|i| u32::try_from(i).ok())
            .ok_or_else(|| {
                err(
                    conn_at,
                    format!(
                        "{conn_tag}: value {v} at index {k} is past the {points} points of the piece"
                    ),
                )
            })?;
        conn.push(idx);
    }
    Ok(Cells { ends, conn })
}

/// Keeps an unstructured grid's cells by their types.
fn grid_cells(
    src: &Source<'_, '_>,
    piece: &Piece,
    cells: &Cells,
    count: u64,
    b: &mut MeshBuilder,
    at: Location,
) -> Result<()> {
    let types_a = find(piece, "Cells", "types", at)?;
    let tag = tag_of(types_a);
    let t_at = line_of(src.file, types_a.at);
    let types = ints(src, types_a, count, &tag)?;
    for (i, &t) in types.iter().enumerate() {
        let c = cells.cell(i);
        let need = match t {
            10 => Some(4),
            5 => Some(3),
            9 => Some(4),
            12 => Some(8),
            13 => Some(6),
            14 => Some(5),
            _ => None,
        };
        if let Some(k) = need {
            if c.len() != k {
                return Err(err(
                    t_at,
                    format!(
                        "{tag}: cell {i} is of type {t} ({}), which has {k} points, but it has {}",
                        vtk_type_name(t),
                        c.len()
                    ),
                ));
            }
        }
        match (t, c) {
            (10, &[p, q, r, s]) => b.tets.push([p, q, r, s]),
            (5, &[p, q, r]) => b.triangles.push([p, q, r]),
            (9, &[p, q, r, s]) => b.triangles.extend(split_quad([p, q, r, s])),
            (12, _) => split_cell(Shape::Hex, c, &mut b.tets),
            (13, _) => split_cell(Shape::Wedge, &vtk_wedge(c), &mut b.tets),
            (14, _) => split_cell(Shape::Pyramid, c, &mut b.tets),
            _ => b.skip(&vtk_type_name(t)),
        }
    }
    Ok(())
}

/// The name a VTK cell type is counted under when skipped.
pub(crate) fn vtk_type_name(t: i128) -> Cow<'static, str> {
    Cow::Borrowed(match t {
        0 => "empty_cell",
        1 => "point1",
        2 => "poly_vertex",
        3 => "line2",
        4 => "polyline",
        5 => "triangle",
        6 => "triangle_strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad4",
        10 => "tetra",
        11 => "voxel",
        12 => "hex8",
        13 => "prism6",
        14 => "pyramid5",
        15 => "pentagonal_prism",
        16 => "hexagonal_prism",
        21 => "line3",
        22 => "tri6",
        23 => "quad8",
        24 => "tet10",
        25 => "hex20",
        26 => "prism15",
        27 => "pyramid13",
        28 => "quad9",
        29 => "hex27",
        42 => "polyhedron",
        _ => return Cow::Owned(format!("vtk_type{t}")),
    })
}

/// How [`write_vtu`] and [`write_vtp`] encode their data arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VtkXmlEncoding {
    /// `format="ascii"`: numbers as text (points as the shortest decimal that reads
    /// back to the same `f32`).
    Ascii,
    /// `format="binary"`: base64 inline, uncompressed.
    Binary,
    /// `format="binary"` with `compressor="vtkZLibDataCompressor"` (blocks of 32 KiB).
    BinaryZlib,
    /// `format="appended"`: raw bytes in `<AppendedData encoding="raw">`, uncompressed.
    Appended,
    /// Raw appended data, zlib-compressed.
    AppendedZlib,
}

impl VtkXmlEncoding {
    fn zlib(self) -> bool {
        matches!(self, Self::BinaryZlib | Self::AppendedZlib)
    }
}

/// An array to write: its name, VTK type, components and little-endian bytes (or
/// text values for ASCII).
struct Out {
    name: &'static str,
    ty: &'static str,
    components: usize,
    bytes: Vec<u8>,
    text: String,
}

/// Block size of compressed data.
const BLOCK: usize = 1 << 15;

/// The header (UInt64) and data of one array, raw.
fn packed(bytes: &[u8], zlib: bool) -> io::Result<(Vec<u8>, Vec<u8>)> {
    if !zlib {
        return Ok(((bytes.len() as u64).to_le_bytes().to_vec(), bytes.to_vec()));
    }
    let blocks: Vec<&[u8]> = if bytes.is_empty() {
        Vec::new()
    } else {
        bytes.chunks(BLOCK).collect()
    };
    let mut head: Vec<u64> = vec![
        blocks.len() as u64,
        BLOCK as u64,
        blocks.last().map_or(0, |b| b.len() as u64),
    ];
    let mut data = Vec::new();
    for b in &blocks {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(b)?;
        let c = z.finish()?;
        head.push(c.len() as u64);
        data.extend_from_slice(&c);
    }
    Ok((head.iter().flat_map(|h| h.to_le_bytes()).collect(), data))
}

fn write_xml<W: Write>(
    w: &mut W,
    kind: Kind,
    points: &[Vec3],
    cells: &[&[u32]],
    types: Option<&[u8]>,
    enc: VtkXmlEncoding,
) -> io::Result<()> {
    let ascii = enc == VtkXmlEncoding::Ascii;
    let coords: Vec<f32> = points.iter().flat_map(|p| p.to_array()).collect();
    let mut conn = Vec::new();
    let mut offsets = Vec::new();
    for c in cells {
        conn.extend(c.iter().map(|&i| i64::from(i)));
        offsets.push(conn.len() as i64);
    }
    let text_of = |v: &mut dyn Iterator<Item = String>| -> String {
        if ascii {
            v.collect::<Vec<_>>().join(" ")
        } else {
            String::new()
        }
    };
    let mk_i64 = |name, v: &[i64]| Out {
        name,
        ty: "Int64",
        components: 1,
        bytes: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        text: text_of(&mut v.iter().map(i64::to_string)),
    };
    let mut arrays = vec![Out {
        name: "Points",
        ty: "Float32",
        components: 3,
        bytes: coords.iter().flat_map(|x| x.to_le_bytes()).collect(),
        text: text_of(&mut coords.iter().map(|x| format!("{x:?}"))),
    }];
    arrays.push(mk_i64("connectivity", &conn));
    arrays.push(mk_i64("offsets", &offsets));
    if let Some(t) = types {
        arrays.push(Out {
            name: "types",
            ty: "UInt8",
            components: 1,
            bytes: t.to_vec(),
            text: text_of(&mut t.iter().map(u8::to_string)),
        });
    }
    let (root, section, count) = match kind {
        Kind::Grid => ("UnstructuredGrid", "Cells", "NumberOfCells"),
        Kind::Poly => ("PolyData", "Polys", "NumberOfPolys"),
    };
    let compressor = if enc.zlib() {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"{root}\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\"{compressor}>"
    )?;
    writeln!(w, "<{root}>")?;
    writeln!(
        w,
        "<Piece NumberOfPoints=\"{}\" {count}=\"{}\">",
        points.len(),
        cells.len()
    )?;
    let mut appended = Vec::new();
    for (k, a) in arrays.iter().enumerate() {
        if k == 0 {
            writeln!(w, "<Points>")?;
        } else if k == 1 {
            writeln!(w, "<{section}>")?;
        }
        let head = format!(
            "<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"",
            a.ty, a.name, a.components
        );
        match enc {
            VtkXmlEncoding::Ascii => {
                writeln!(w, "{head} format=\"ascii\">\n{}\n</DataArray>", a.text)?;
            }
            VtkXmlEncoding::Binary | VtkXmlEncoding::BinaryZlib => {
                let (h, d) = packed(&a.bytes, enc.zlib())?;
                let b64 = &base64::engine::general_purpose::STANDARD;
                let body = if enc.zlib() {
                    b64.encode(&h) + &b64.encode(&d)
                } else {
                    b64.encode([h, d].concat())
                };
                writeln!(w, "{head} format=\"binary\">\n{body}\n</DataArray>")?;
            }
            VtkXmlEncoding::Appended | VtkXmlEncoding::AppendedZlib => {
                writeln!(
                    w,
                    "{head} format=\"appended\" offset=\"{}\"/>",
                    appended.len()
                )?;
                let (h, d) = packed(&a.bytes, enc.zlib())?;
                appended.extend_from_slice(&h);
                appended.extend_from_slice(&d);
            }
        }
        if k == 0 {
            writeln!(w, "</Points>")?;
        }
    }
    writeln!(w, "</{section}>")?;
    writeln!(w, "</Piece>")?;
    writeln!(w, "</{root}>")?;
    if matches!(enc, VtkXmlEncoding::Appended | VtkXmlEncoding::AppendedZlib) {
        write!(w, "<AppendedData encoding=\"raw\">\n_")?;
        w.write_all(&appended)?;
        writeln!(w, "\n</AppendedData>")?;
    }
    writeln!(w, "</VTKFile>")
}

/// Writes a tet mesh as a VTK XML unstructured grid (`.vtu`: `Float32` points,
/// `Int64` connectivity and offsets, `UInt8` types 10) in encoding `enc`, with
/// a `UInt64` header type. What it writes reads back exactly with [`parse_vtu`].
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_vtu<W: Write>(w: &mut W, mesh: &TetMesh, enc: VtkXmlEncoding) -> io::Result<()> {
    check(&mesh.positions, &mesh.tets, "tet")?;
    let cells: Vec<&[u32]> = mesh.tets.iter().map(<[u32; 4]>::as_slice).collect();
    let types = vec![10u8; cells.len()];
    write_xml(w, Kind::Grid, &mesh.positions, &cells, Some(&types), enc)
}

/// Writes triangles as a VTK XML unstructured grid of type-5 cells (what
/// [`save_mesh`](super::save_mesh) writes to a `.vtu` without tets).
pub(super) fn write_vtu_triangles<W: Write>(
    w: &mut W,
    mesh: &TriMesh,
    enc: VtkXmlEncoding,
) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    let cells: Vec<&[u32]> = mesh.triangles.iter().map(<[u32; 3]>::as_slice).collect();
    let types = vec![5u8; cells.len()];
    write_xml(w, Kind::Grid, &mesh.positions, &cells, Some(&types), enc)
}

/// Writes a triangle surface as VTK XML polydata (`.vtp`: `Float32` points, the
/// triangles as `<Polys>`) in encoding `enc`. What it writes reads back exactly with
/// [`parse_vtp`].
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_vtp<W: Write>(w: &mut W, mesh: &TriMesh, enc: VtkXmlEncoding) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    let cells: Vec<&[u32]> = mesh.triangles.iter().map(<[u32; 3]>::as_slice).collect();
    write_xml(w, Kind::Poly, &mesh.positions, &cells, None, enc)
}
