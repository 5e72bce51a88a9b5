//! Gmsh `.msh`, ASCII: versions 1, 2 (2.0 to 2.2) and 4.1.
//!
//! # What is read
//! - **Version 1** (no `$MeshFormat`): `$NOD` (a count, then `id x y z` lines) and
//!   `$ELM` (a count, then `id type physical elementary n node…` lines).
//! - **Version 2**: `$MeshFormat` `2.x 0 8`, `$Nodes` (a count, then `id x y z`
//!   lines) and `$Elements` (a count, then `id type ntags tag… node…` lines).
//! - **Version 4.1**: `$Nodes` as entity blocks (`dim entity parametric n`, then `n`
//!   lines of one node tag each, then `n` lines of `x y z`, followed by the `u`, `v`,
//!   `w` parameters of a parametric block, which are ignored) and `$Elements` as
//!   entity blocks (`dim entity type n`, then `n` lines of `tag node…`). The totals in
//!   each section's header must match its blocks.
//!
//! Node ids are kept as [`MeshFile::node_ids`](super::MeshFile::node_ids); they need
//! not be contiguous. Element type 4 (4-node tetrahedron) becomes a tet and type 2
//! (3-node triangle) a triangle; types 5 (8-node hexahedron), 6 (6-node prism) and 7
//! (5-node pyramid) are split into 6, 3 and 2 tets (see [`split`](super::split), the
//! same split as the VTK readers use); every other type is skipped and counted under
//! a name such as `line2`, `tet10`, `quad4` or `point1` (`typeN` for a type this
//! reader does not know). Skipped elements' node ids must still be defined. Physical and
//! elementary tags are ignored.
//!
//! Every other section (`$Entities`, `$PhysicalNames`, `$NodeData`, `$Comments`,
//! `$Periodic`, ...) is skipped up to its `$End…` line. Binary files (file type 1)
//! and version 4.0 are refused with a message saying so; re-save them from Gmsh as
//! ASCII version 4.1 or 2.2.

use super::build::{capacity, MeshBuilder};
use super::split::{split_cell, Shape};
use super::text::{err, show, Line, Result, Scanner};
use super::{ImportOptions, Location, MeshError, MeshFile};

/// Reads a Gmsh ASCII `.msh` file (see the [module docs](self)).
///
/// # Errors
/// A [`MeshError`] located at the line that is malformed: a bad number, an element
/// that refers to an undefined node, a node id defined twice, a non-finite
/// coordinate, a count that disagrees with the data, a missing `$End…` line (the
/// file is truncated), an unsupported version or a binary file.
pub fn parse_gmsh(bytes: &[u8], opts: &ImportOptions) -> std::result::Result<MeshFile, MeshError> {
    let mut b = MeshBuilder::new(opts)?;
    let mut sc = Scanner::new(bytes, None);
    let mut version = None;
    let mut nodes_read = false;
    let mut elements_read = false;
    while let Some(line) = sc.next_content_line() {
        let Some(head) = line.head() else { continue };
        if !head.starts_with(b"$") {
            return Err(err(
                line.at,
                format!(
                    "expected a section header such as `$Nodes`, found {}{}",
                    show(head),
                    if version.is_none() && !nodes_read {
                        " (is this a Gmsh .msh file?)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let name = String::from_utf8_lossy(head.get(1..).unwrap_or_default()).into_owned();
        let mut fields = line.fields();
        fields.next();
        fields.finish("a section header")?;
        match head {
            b"$MeshFormat" => {
                if version.is_some() || nodes_read {
                    return Err(err(line.at, "a second $MeshFormat section"));
                }
                version = Some(mesh_format(&mut sc)?);
            }
            b"$NOD" | b"$Nodes" | b"$ELM" | b"$Elements" => {
                let v1 = matches!(head, b"$NOD" | b"$ELM");
                let v = match (version, v1) {
                    (None, true) => Version::V1,
                    (Some(v), false) => v,
                    (None, false) => {
                        return Err(err(line.at, format!("${name} before $MeshFormat")))
                    }
                    (Some(_), true) => {
                        return Err(err(
                            line.at,
                            format!(
                            "${name} is a version 1 section, but $MeshFormat gives a later version"
                        ),
                        ))
                    }
                };
                let s = Section::new(&name, v1);
                let elements = matches!(head, b"$ELM" | b"$Elements");
                let (done, before) = if elements {
                    (elements_read, nodes_read)
                } else {
                    (nodes_read, true)
                };
                if done {
                    return Err(err(line.at, format!("a second {} section", s.title)));
                }
                if !before {
                    return Err(err(line.at, format!("{} before the node section", s.title)));
                }
                match (elements, v) {
                    (false, Version::V41) => nodes_v4(&mut sc, &s, &mut b)?,
                    (false, _) => nodes_v12(&mut sc, &s, &mut b)?,
                    (true, Version::V41) => elements_v4(&mut sc, &s, &mut b)?,
                    (true, _) => elements_v12(&mut sc, &s, v, &mut b)?,
                }
                if elements {
                    elements_read = true;
                } else {
                    nodes_read = true;
                }
            }
            _ if name.starts_with("End") || name.starts_with("END") => {
                return Err(err(line.at, format!("${name} without a section to close")))
            }
            _ => skip_section(&mut sc, &line, &name)?,
        }
    }
    if !nodes_read {
        return Err(err(
            Location::File,
            if bytes.trim_ascii().is_empty() {
                "the file is empty".to_owned()
            } else {
                "no $Nodes (or version 1 $NOD) section".to_owned()
            },
        ));
    }
    Ok(b.finish())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Version {
    V1,
    V2,
    V41,
}

/// A section being read: its header (`$Nodes`) and its closing line (`$EndNodes`,
/// or `$ENDNOD` in version 1).
struct Section {
    title: String,
    end: String,
}

impl Section {
    fn new(name: &str, v1: bool) -> Self {
        Self {
            title: format!("${name}"),
            end: if v1 {
                format!("$END{name}")
            } else {
                format!("$End{name}")
            },
        }
    }
}

/// Reads `$MeshFormat` after its header line.
fn mesh_format(sc: &mut Scanner<'_>) -> Result<Version> {
    let line = data_line(sc, "$MeshFormat", String::new)?;
    let mut f = line.fields();
    let ver = f.word("the format version")?;
    let file_type: u32 = f.int("the file type")?;
    let _data_size: u32 = f.int("the data size")?;
    f.finish("the $MeshFormat line")?;
    let v = match ver {
        b"2" | b"2.0" | b"2.1" | b"2.2" => Version::V2,
        b"4.1" => Version::V41,
        b"4" | b"4.0" => {
            return Err(err(
                line.at,
                "Gmsh format 4.0 is not supported; re-save as version 4.1 or 2.2",
            ))
        }
        _ => {
            return Err(err(
                line.at,
                format!(
                    "unsupported Gmsh format version {} (1, 2.x and 4.1 are read)",
                    show(ver)
                ),
            ))
        }
    };
    match file_type {
        0 => {}
        1 => {
            return Err(err(
                line.at,
                "binary .msh is not supported; re-save as ASCII",
            ))
        }
        _ => {
            return Err(err(
                line.at,
                format!("file type {file_type} (expected 0 for ASCII)"),
            ))
        }
    }
    expect_end(sc, "$MeshFormat", "$EndMeshFormat", String::new)?;
    Ok(v)
}

/// The next data line of `section`: an error if the file ends (truncated) or the
/// section ends first; `progress` says how far the section got ("after 3 of the 8
/// nodes its header gives").
fn data_line<'a>(
    sc: &mut Scanner<'a>,
    section: &str,
    progress: impl Fn() -> String,
) -> Result<Line<'a>> {
    let Some(line) = sc.next_content_line() else {
        return Err(err(
            sc.end(),
            format!(
                "the file is truncated: it ends inside the {section} section{}",
                progress()
            ),
        ));
    };
    if line.head().is_some_and(|h| h.starts_with(b"$")) {
        return Err(err(
            line.at,
            format!("the {section} section ends early{}", progress()),
        ));
    }
    Ok(line)
}

/// The closing line of `section`; `more` describes the count the data went past.
fn expect_end(
    sc: &mut Scanner<'_>,
    section: &str,
    end: &str,
    more: impl Fn() -> String,
) -> Result<()> {
    match sc.next_content_line() {
        None => Err(err(
            sc.end(),
            format!("the file is truncated: {end} is missing"),
        )),
        Some(line) if line.is(end) => Ok(()),
        Some(line) if line.head().is_some_and(|h| h.starts_with(b"$")) => Err(err(
            line.at,
            format!("expected {end}, found {}", show(line.text.trim_ascii())),
        )),
        Some(line) => Err(err(
            line.at,
            format!("the {section} section holds more than{}", more()),
        )),
    }
}

fn of_count(i: u64, n: u64, what: &str) -> String {
    format!(", after {i} of the {n} {what} its header gives")
}

/// Skips a section this reader does not use, up to its `$End…` line.
fn skip_section(sc: &mut Scanner<'_>, header: &Line<'_>, name: &str) -> Result<()> {
    let end = format!("$End{name}");
    let end_v1 = format!("$END{name}");
    while let Some(line) = sc.next_content_line() {
        if line.is(&end) || line.is(&end_v1) {
            return Ok(());
        }
    }
    Err(MeshError::new(
        sc.end(),
        format!(
            "the file is truncated: the ${name} section (from line {}) has no {end}",
            match header.at {
                Location::Line(l) => l,
                _ => 0,
            }
        ),
    ))
}

/// Reads a node section of version 1 or 2 after its header line.
fn nodes_v12(sc: &mut Scanner<'_>, s: &Section, b: &mut MeshBuilder) -> Result<()> {
    let sec = &s.title;
    let head = data_line(sc, sec, String::new)?;
    let mut f = head.fields();
    let n: u64 = f.int("the number of nodes")?;
    f.finish("the node count line")?;
    b.reserve_nodes(capacity(n, sc.remaining(), 8));
    for i in 0..n {
        let line = data_line(sc, sec, || of_count(i, n, "nodes"))?;
        let mut f = line.fields();
        let id: u64 = f.int("a node id")?;
        let p = f.point(b.scale())?;
        f.finish("a node line (id x y z)")?;
        b.add_node(id, p, line.at)?;
    }
    expect_end(sc, sec, &s.end, || {
        format!(" the {n} nodes its header gives")
    })
}

/// Reads a version 4.1 `$Nodes` section after its header line.
fn nodes_v4(sc: &mut Scanner<'_>, s: &Section, b: &mut MeshBuilder) -> Result<()> {
    let sec = &s.title;
    let head = data_line(sc, sec, String::new)?;
    let mut f = head.fields();
    let blocks: u64 = f.int("the number of entity blocks")?;
    let total: u64 = f.int("the number of nodes")?;
    let _min: u64 = f.int("the smallest node tag")?;
    let _max: u64 = f.int("the largest node tag")?;
    f.finish("the $Nodes header")?;
    b.reserve_nodes(capacity(total, sc.remaining(), 8));
    let mut seen = 0u64;
    let mut tags = Vec::new();
    for blk in 0..blocks {
        let line = data_line(sc, sec, || of_count(blk, blocks, "entity blocks"))?;
        let mut f = line.fields();
        let dim: u32 = f.int("the entity dimension")?;
        let _entity: i64 = f.int("the entity tag")?;
        let parametric: u32 = f.int("the parametric flag")?;
        let n: u64 = f.int("the number of nodes in the block")?;
        f.finish("an entity block header (dim entity parametric count)")?;
        if dim > 3 || parametric > 1 {
            return Err(err(
                line.at,
                format!("bad entity block header: dimension {dim}, parametric {parametric}"),
            ));
        }
        seen = seen.saturating_add(n);
        if seen > total {
            return Err(err(
                line.at,
                format!("the $Nodes blocks hold more than the {total} nodes its header gives"),
            ));
        }
        let params = if parametric == 1 { dim as usize } else { 0 };
        tags.clear();
        tags.reserve(capacity(n, sc.remaining(), 2));
        for i in 0..n {
            let line = data_line(sc, sec, || of_count(i, n, "node tags the block header"))?;
            let mut f = line.fields();
            tags.push((f.int::<u64>("a node tag")?, line.at));
            f.finish("a node tag line")?;
        }
        for (i, &(tag, _)) in tags.iter().enumerate() {
            let line = data_line(sc, sec, || {
                of_count(i as u64, n, "node coordinates the block header")
            })?;
            let mut f = line.fields();
            let p = f.point(b.scale())?;
            for _ in 0..params {
                f.any_real("a parametric coordinate")?;
            }
            f.finish("a node coordinate line")?;
            b.add_node(tag, p, line.at)?;
        }
    }
    if seen != total {
        return Err(err(
            head.at,
            format!("the $Nodes header gives {total} nodes, but its blocks hold {seen}"),
        ));
    }
    expect_end(sc, sec, &s.end, || {
        format!(" the {blocks} entity blocks its header gives")
    })
}

/// A Gmsh element type: its name and node count, if this reader knows it.
fn element_type(t: u32) -> Option<(&'static str, usize)> {
    Some(match t {
        1 => ("line2", 2),
        2 => ("tri3", 3),
        3 => ("quad4", 4),
        4 => ("tet4", 4),
        5 => ("hex8", 8),
        6 => ("prism6", 6),
        7 => ("pyramid5", 5),
        8 => ("line3", 3),
        9 => ("tri6", 6),
        10 => ("quad9", 9),
        11 => ("tet10", 10),
        12 => ("hex27", 27),
        13 => ("prism18", 18),
        14 => ("pyramid14", 14),
        15 => ("point1", 1),
        16 => ("quad8", 8),
        17 => ("hex20", 20),
        18 => ("prism15", 15),
        19 => ("pyramid13", 13),
        20 => ("tri9", 9),
        21 => ("tri10", 10),
        22 => ("tri12", 12),
        23 => ("tri15", 15),
        24 => ("tri15i", 15),
        25 => ("tri21", 21),
        26 => ("line4", 4),
        27 => ("line5", 5),
        28 => ("line6", 6),
        29 => ("tet20", 20),
        30 => ("tet35", 35),
        31 => ("tet56", 56),
        92 => ("hex64", 64),
        93 => ("hex125", 125),
        _ => return None,
    })
}

/// Checks an element's node count against its type, resolves its nodes (defined in
/// `source`) and keeps it (tet4, tri3) or counts it as skipped.
fn add_element<'a>(
    b: &mut MeshBuilder,
    line: &Line<'_>,
    id: u64,
    ty: u32,
    nodes: impl Iterator<Item = &'a [u8]> + Clone,
    source: &str,
) -> Result<()> {
    let count = nodes.clone().count();
    let known = element_type(ty);
    if let Some((name, n)) = known {
        if count != n {
            return Err(err(
                line.at,
                format!("element {id} ({name}) has {count} nodes; {name} has {n}"),
            ));
        }
    } else if count == 0 {
        return Err(err(line.at, format!("element {id} has no nodes")));
    }
    let mut idx = [0u32; 8];
    for (k, tok) in nodes.enumerate() {
        let node: u64 = super::text::parse_int(tok, line.at, "a node id")?;
        let i = b.resolve(node, line.at, || format!("element {id}"), source)?;
        if let Some(slot) = idx.get_mut(k) {
            *slot = i;
        }
    }
    match ty {
        4 => b.tets.push([idx[0], idx[1], idx[2], idx[3]]),
        2 => b.triangles.push([idx[0], idx[1], idx[2]]),
        5 => split_cell(Shape::Hex, &idx, &mut b.tets),
        6 => split_cell(Shape::Wedge, &idx[..6], &mut b.tets),
        7 => split_cell(Shape::Pyramid, &idx[..5], &mut b.tets),
        _ => match known {
            Some((name, _)) => b.skip(name),
            None => b.skip(&format!("type{ty}")),
        },
    }
    Ok(())
}

/// Reads an element section of version 1 (`$ELM`) or 2 (`$Elements`) after its
/// header line.
fn elements_v12(sc: &mut Scanner<'_>, s: &Section, v: Version, b: &mut MeshBuilder) -> Result<()> {
    let sec = &s.title;
    let source = if v == Version::V1 {
        "the $NOD section"
    } else {
        "the $Nodes section"
    };
    let head = data_line(sc, sec, String::new)?;
    let mut f = head.fields();
    let n: u64 = f.int("the number of elements")?;
    f.finish("the element count line")?;
    for i in 0..n {
        let line = data_line(sc, sec, || of_count(i, n, "elements"))?;
        let mut f = line.fields();
        let id: u64 = f.int("an element id")?;
        let ty: u32 = f.int("an element type")?;
        if v == Version::V1 {
            let _phys: i64 = f.int("the physical region")?;
            let _elem: i64 = f.int("the elementary region")?;
            let count: usize = f.int("the number of nodes")?;
            if f.left() != count {
                return Err(err(
                    line.at,
                    format!(
                        "element {id} says it has {count} nodes but lists {}",
                        f.left()
                    ),
                ));
            }
        } else {
            let ntags: usize = f.int("the number of tags")?;
            for _ in 0..ntags {
                let _tag: i64 = f.int("a tag")?;
            }
        }
        add_element(b, &line, id, ty, f, source)?;
    }
    expect_end(sc, sec, &s.end, || {
        format!(" the {n} elements its header gives")
    })
}

/// Reads a version 4.1 `$Elements` section after its header line.
fn elements_v4(sc: &mut Scanner<'_>, s: &Section, b: &mut MeshBuilder) -> Result<()> {
    let sec = &s.title;
    let head = data_line(sc, sec, String::new)?;
    let mut f = head.fields();
    let blocks: u64 = f.int("the number of entity blocks")?;
    let total: u64 = f.int("the number of elements")?;
    let _min: u64 = f.int("the smallest element tag")?;
    let _max: u64 = f.int("the largest element tag")?;
    f.finish("the $Elements header")?;
    let mut seen = 0u64;
    for blk in 0..blocks {
        let line = data_line(sc, sec, || of_count(blk, blocks, "entity blocks"))?;
        let mut f = line.fields();
        let _dim: u32 = f.int("the entity dimension")?;
        let _entity: i64 = f.int("the entity tag")?;
        let ty: u32 = f.int("the element type")?;
        let n: u64 = f.int("the number of elements in the block")?;
        f.finish("an entity block header (dim entity type count)")?;
        seen = seen.saturating_add(n);
        if seen > total {
            return Err(err(
                line.at,
                format!(
                    "the $Elements blocks hold more than the {total} elements its header gives"
                ),
            ));
        }
        for i in 0..n {
            let line = data_line(sc, sec, || of_count(i, n, "elements the block header"))?;
            let mut f = line.fields();
            let id: u64 = f.int("an element tag")?;
            add_element(b, &line, id, ty, f, "the $Nodes section")?;
        }
    }
    if seen != total {
        return Err(err(
            head.at,
            format!("the $Elements header gives {total} elements, but its blocks hold {seen}"),
        ));
    }
    expect_end(sc, sec, &s.end, || {
        format!(" the {blocks} entity blocks its header gives")
    })
}
