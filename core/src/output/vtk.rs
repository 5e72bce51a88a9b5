//! VTK legacy ASCII PolyData files (`.vtk`), the simplest format ParaView and VisIt
//! open.
//!
//! A file holds one triangle surface: a `POINTS` block (one point a line), a
//! `POLYGONS` block (`3 a b c` a line, 0-based point indices) and, when fields are
//! given, a `POINT_DATA` block with one `VECTORS` or `SCALARS` section per field.
//!
//! # Numbers
//! Values are written as the shortest decimal that reads back to the same `f32`
//! (plain notation between 1e-4 and 1e7, exponent notation outside), so a reader that
//! parses them as `f32` gets the input bit for bit. A non-finite value (NaN or
//! infinite), in the positions or in a field, is written as `0`; nothing else marks
//! it.
//!
//! # Names
//! The title is cut at its first line break and to 255 bytes (the format's limit);
//! an empty title becomes `viscera`. Field names are encoded the way VTK itself
//! encodes them: a byte that is whitespace, a control character, non-ASCII or `%` is
//! written as `%XX` (hex), which VTK's reader turns back into the byte, so a name
//! such as `"von Mises"` survives. An empty name becomes `field`.

use super::file_stem;
use crate::World;
use glam::Vec3;
use std::collections::{HashMap, HashSet};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Write a triangle surface (positions in m, triangles as node indices) with optional
/// per-point vector fields (e.g. `"displacement"`, `"velocity"`) and scalar fields, to
/// `w`, as a VTK legacy ASCII PolyData file.
///
/// Vector fields are written before scalar fields, each in the order given.
/// Non-finite values are written as 0 (see the module docs). `w` gets many small
/// writes: wrap a file in a [`BufWriter`].
///
/// # Errors
/// - [`io::ErrorKind::InvalidInput`], before anything is written, if a triangle has a
///   node index `≥ positions.len()` (the message names the triangle) or a field's
///   length is not `positions.len()` (the message names the field);
/// - any error of `w`.
pub fn write_vtk_polydata<W: Write>(
    w: &mut W,
    title: &str,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    point_vectors: &[(&str, &[Vec3])],
    point_scalars: &[(&str, &[f32])],
) -> io::Result<()> {
    write_polydata(
        w,
        title,
        positions,
        false,
        triangles,
        point_vectors,
        point_scalars,
    )
}

/// [`write_vtk_polydata`], with one `VERTICES` cell per point when `vertices` is set
/// (so that a cloud of points shows in ParaView).
fn write_polydata<W: Write>(
    w: &mut W,
    title: &str,
    positions: &[Vec3],
    vertices: bool,
    triangles: &[[u32; 3]],
    point_vectors: &[(&str, &[Vec3])],
    point_scalars: &[(&str, &[f32])],
) -> io::Result<()> {
    validate(positions.len(), triangles, point_vectors, point_scalars)?;
    let n = positions.len();

    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{}", clean_title(title))?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET POLYDATA")?;
    writeln!(w, "POINTS {n} float")?;
    for p in positions {
        write_vec3(w, *p)?;
    }
    if vertices && n > 0 {
        writeln!(w, "VERTICES {n} {}", 2 * n)?;
        for i in 0..n {
            writeln!(w, "1 {i}")?;
        }
    }
    if !triangles.is_empty() {
        writeln!(w, "POLYGONS {} {}", triangles.len(), 4 * triangles.len())?;
        for [a, b, c] in triangles {
            writeln!(w, "3 {a} {b} {c}")?;
        }
    }
    if !point_vectors.is_empty() || !point_scalars.is_empty() {
        writeln!(w, "POINT_DATA {n}")?;
        for (name, values) in point_vectors {
            writeln!(w, "VECTORS {} float", encode_name(name))?;
            for v in *values {
                write_vec3(w, *v)?;
            }
        }
        for (name, values) in point_scalars {
            writeln!(w, "SCALARS {} float 1", encode_name(name))?;
            writeln!(w, "LOOKUP_TABLE default")?;
            for v in *values {
                write_num(w, *v)?;
                writeln!(w)?;
            }
        }
    }
    Ok(())
}

/// Write the surface of every body of `world` at its current state, one file per
/// body, to `DIR/{body_name}_{frame:05}.vtk`; returns the paths in body order.
///
/// Each file holds the body's [`surface`](crate::world::Body::surface) over the nodes
/// it uses (numbered 0.. in increasing world node id), with the point fields
/// `displacement` (position − rest position, m) and `velocity` (m/s). A body without
/// a surface (a tool, or point masses) is written as all its nodes, each a `VERTICES`
/// cell, with the same fields and, when its nodes are tool spheres, a scalar field
/// `radius` (m; 0 for a node that is not a sphere), for ParaView's sphere glyphs.
/// `dir` is created if missing.
///
/// Body names are made file-safe: ASCII letters, digits, `-` and `_` are kept, every
/// other character becomes `_`, the name is cut to 64 characters, and an empty name
/// becomes `body`. When two bodies end up with the same file name, the later one gets
/// its body index appended (`liver_1_00000.vtk`), so no file overwrites another and
/// the names are the same at every frame.
///
/// # Errors
/// Creating `dir` or a file, or writing, fails; or a body refers to a node the world
/// does not have ([`io::ErrorKind::InvalidData`]).
pub fn write_world_surfaces(dir: &Path, frame: usize, world: &World) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let nodes = world.nodes();
    let x = &nodes.positions;
    let mut sphere_radius = HashMap::new();
    for tool in world.tools() {
        for (s, &n) in tool.desc.spheres.iter().zip(&tool.nodes) {
            sphere_radius.insert(n as usize, s.radius);
        }
    }
    let mut used_names = HashSet::new();
    let mut paths = Vec::with_capacity(world.bodies().len());
    for (b, body) in world.bodies().iter().enumerate() {
        let bad_node = || {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "body {b} ({:?}) refers to a node the world does not have",
                    body.name
                ),
            )
        };
        let as_points = body.surface.is_empty();
        let (local_nodes, tris) = if as_points {
            if body.nodes.end as usize > x.len() {
                return Err(bad_node());
            }
            (
                (body.nodes.start as usize..body.nodes.end as usize).collect(),
                Vec::new(),
            )
        } else {
            compact_surface(&body.surface, x.len()).ok_or_else(bad_node)?
        };
        // The arenas have one entry per node; `get` keeps a broken one from panicking.
        let at = |v: &[Vec3], i: usize| v.get(i).copied().unwrap_or(Vec3::ZERO);
        let positions: Vec<Vec3> = local_nodes.iter().map(|&i| x[i]).collect();
        let displacement: Vec<Vec3> = local_nodes
            .iter()
            .map(|&i| x[i] - at(&nodes.rest_positions, i))
            .collect();
        let velocity: Vec<Vec3> = local_nodes
            .iter()
            .map(|&i| at(&nodes.velocities, i))
            .collect();
        let radius: Vec<f32> = local_nodes
            .iter()
            .map(|i| sphere_radius.get(i).copied().unwrap_or(0.0))
            .collect();
        let has_spheres = as_points && local_nodes.iter().any(|i| sphere_radius.contains_key(i));
        let scalars: &[(&str, &[f32])] = if has_spheres {
            &[("radius", &radius)]
        } else {
            &[]
        };

        let mut stem = file_stem(&body.name);
        if !used_names.insert(stem.clone()) {
            let mut k = b;
            loop {
                let candidate = format!("{stem}_{k}");
                if used_names.insert(candidate.clone()) {
                    stem = candidate;
                    break;
                }
                k += 1;
            }
        }
        let path = dir.join(format!("{stem}_{frame:05}.vtk"));
        let mut out = BufWriter::new(File::create(&path)?);
        let title = format!(
            "viscera body {} frame {frame} t={} s",
            body.name,
            world.time()
        );
        write_polydata(
            &mut out,
            &title,
            &positions,
            as_points,
            &tris,
            &[("displacement", &displacement), ("velocity", &velocity)],
            scalars,
        )?;
        out.flush()?;
        paths.push(path);
    }
    Ok(paths)
}

/// The nodes a surface uses (world ids, increasing) and the surface renumbered over
/// them; `None` if a node id is `≥ node_count`.
fn compact_surface(surface: &[[u32; 3]], node_count: usize) -> Option<(Vec<usize>, Vec<[u32; 3]>)> {
    let mut used: Vec<usize> = surface.iter().flatten().map(|&i| i as usize).collect();
    if used.iter().any(|&i| i >= node_count) {
        return None;
    }
    used.sort_unstable();
    used.dedup();
    // `used` is sorted, so a binary search gives each world id its local index.
    let local = |i: u32| used.binary_search(&(i as usize)).ok().map(|k| k as u32);
    let tris = surface
        .iter()
        .map(|t| Some([local(t[0])?, local(t[1])?, local(t[2])?]))
        .collect::<Option<Vec<_>>>()?;
    Some((used, tris))
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn validate(
    n: usize,
    triangles: &[[u32; 3]],
    point_vectors: &[(&str, &[Vec3])],
    point_scalars: &[(&str, &[f32])],
) -> io::Result<()> {
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
            return Err(invalid(format!(
                "triangle {t} {tri:?} refers to point {bad}, but there are only {n} points"
            )));
        }
    }
    for (name, values) in point_vectors {
        if values.len() != n {
            return Err(invalid(format!(
                "point vector field {name:?} has {} values, expected {n} (one per point)",
                values.len()
            )));
        }
    }
    for (name, values) in point_scalars {
        if values.len() != n {
            return Err(invalid(format!(
                "point scalar field {name:?} has {} values, expected {n} (one per point)",
                values.len()
            )));
        }
    }
    Ok(())
}

/// The title as one line of at most 255 bytes.
fn clean_title(title: &str) -> &str {
    let line = title.lines().next().unwrap_or("").trim_end();
    let mut end = line.len().min(255);
    while !line.is_char_boundary(end) {
        end -= 1;
    }
    if end == 0 {
        "viscera"
    } else {
        &line[..end]
    }
}

/// A field name in VTK's own `%XX` encoding (see the module docs).
fn encode_name(name: &str) -> String {
    if name.is_empty() {
        return "field".to_owned();
    }
    let mut s = String::with_capacity(name.len());
    for &byte in name.as_bytes() {
        if byte.is_ascii_graphic() && byte != b'%' {
            s.push(char::from(byte));
        } else {
            s.push_str(&format!("%{byte:02X}"));
        }
    }
    s
}

fn write_num<W: Write>(w: &mut W, v: f32) -> io::Result<()> {
    if !v.is_finite() || v == 0.0 {
        return w.write_all(b"0");
    }
    let a = v.abs();
    if (1e-4..1e7).contains(&a) {
        write!(w, "{v}")
    } else {
        write!(w, "{v:e}")
    }
}

fn write_vec3<W: Write>(w: &mut W, v: Vec3) -> io::Result<()> {
    write_num(w, v.x)?;
    w.write_all(b" ")?;
    write_num(w, v.y)?;
    w.write_all(b" ")?;
    write_num(w, v.z)?;
    writeln!(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::procedural;
    use crate::{Material, SceneBuilder, ToolDesc, ToolPose};

    /// What the test reader found in a file.
    #[derive(Debug, Default)]
    struct Parsed {
        title: String,
        points: Vec<Vec3>,
        polygons: Vec<Vec<u32>>,
        vertices: usize,
        vectors: Vec<(String, Vec<Vec3>)>,
        scalars: Vec<(String, Vec<f32>)>,
    }

    /// A strict reader of the subset of the format the writer emits.
    fn parse(text: &str) -> Parsed {
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[2], "ASCII");
        assert_eq!(lines[3], "DATASET POLYDATA");
        let mut out = Parsed {
            title: lines[1].to_owned(),
            ..Parsed::default()
        };
        let num = |s: &str| -> f32 { s.parse().unwrap_or_else(|_| panic!("bad number {s:?}")) };
        let vec3 = |line: &str| -> Vec3 {
            let f: Vec<f32> = line.split_whitespace().map(num).collect();
            assert_eq!(f.len(), 3, "{line:?}");
            Vec3::new(f[0], f[1], f[2])
        };
        let mut i = 4;
        let mut n_points = None;
        while i < lines.len() {
            let head: Vec<&str> = lines[i].split_whitespace().collect();
            i += 1;
            match head[0] {
                "POINTS" => {
                    assert_eq!(head.len(), 3);
                    assert_eq!(head[2], "float");
                    let n: usize = head[1].parse().unwrap();
                    n_points = Some(n);
                    out.points = lines[i..i + n].iter().map(|l| vec3(l)).collect();
                    i += n;
                }
                "POLYGONS" => {
                    let (m, size): (usize, usize) =
                        (head[1].parse().unwrap(), head[2].parse().unwrap());
                    let mut total = 0;
                    for l in &lines[i..i + m] {
                        let v: Vec<u32> =
                            l.split_whitespace().map(|s| s.parse().unwrap()).collect();
                        assert_eq!(v[0] as usize, v.len() - 1, "{l:?}");
                        total += v.len();
                        out.polygons.push(v[1..].to_vec());
                    }
                    assert_eq!(total, size, "POLYGONS size");
                    i += m;
                }
                "VERTICES" => {
                    let (m, size): (usize, usize) =
                        (head[1].parse().unwrap(), head[2].parse().unwrap());
                    assert_eq!(size, 2 * m);
                    for (k, l) in lines[i..i + m].iter().enumerate() {
                        assert_eq!(*l, format!("1 {k}"));
                    }
                    out.vertices = m;
                    i += m;
                }
                "POINT_DATA" => {
                    assert_eq!(head[1].parse::<usize>().unwrap(), n_points.unwrap());
                }
                "VECTORS" => {
                    assert_eq!(head[2], "float");
                    let n = n_points.unwrap();
                    let v = lines[i..i + n].iter().map(|l| vec3(l)).collect();
                    out.vectors.push((head[1].to_owned(), v));
                    i += n;
                }
                "SCALARS" => {
                    assert_eq!(&head[2..], ["float", "1"]);
                    assert_eq!(lines[i], "LOOKUP_TABLE default");
                    i += 1;
                    let n = n_points.unwrap();
                    let v = lines[i..i + n].iter().map(|l| num(l.trim())).collect();
                    out.scalars.push((head[1].to_owned(), v));
                    i += n;
                }
                other => panic!("unexpected section {other:?}"),
            }
        }
        out
    }

    fn write_to_string(
        title: &str,
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        vectors: &[(&str, &[Vec3])],
        scalars: &[(&str, &[f32])],
    ) -> io::Result<String> {
        let mut buf = Vec::new();
        write_vtk_polydata(&mut buf, title, positions, triangles, vectors, scalars)?;
        Ok(String::from_utf8(buf).expect("ASCII output"))
    }

    fn tetrahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.123_456_7, -1.5e-6, 3.0e8),
            Vec3::new(-0.05, 0.25, 0.1),
            Vec3::new(1.0 / 3.0, 2.0 / 3.0, -7.25),
        ];
        let t = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        (p, t)
    }

    #[test]
    fn polydata_round_trips() {
        let (p, t) = tetrahedron();
        let disp: Vec<Vec3> = p.iter().map(|x| *x * 0.01 - Vec3::X * 1e-9).collect();
        let vel = vec![Vec3::new(1.0, -2.0, 0.5); 4];
        let pressure = [1.0, -0.001, 12345.678, 1e-20];
        let text = write_to_string(
            "test surface",
            &p,
            &t,
            &[("displacement", &disp), ("velocity", &vel)],
            &[("pressure", &pressure)],
        )
        .unwrap();
        let parsed = parse(&text);
        assert_eq!(parsed.title, "test surface");
        // The writer prints the shortest round-trip decimal, so the values are exact.
        assert_eq!(parsed.points, p);
        assert_eq!(parsed.polygons.len(), t.len());
        for (a, b) in parsed.polygons.iter().zip(&t) {
            assert_eq!(a.as_slice(), b.as_slice());
        }
        let names: Vec<&str> = parsed.vectors.iter().map(|v| v.0.as_str()).collect();
        assert_eq!(names, ["displacement", "velocity"]);
        assert_eq!(parsed.vectors[0].1, disp);
        assert_eq!(parsed.vectors[1].1, vel);
        assert_eq!(parsed.scalars.len(), 1);
        assert_eq!(parsed.scalars[0].0, "pressure");
        assert_eq!(parsed.scalars[0].1, pressure);
    }

    #[test]
    fn non_finite_values_are_written_as_zero() {
        let p = [
            Vec3::new(f32::NAN, 1.0, f32::INFINITY),
            Vec3::new(2.0, f32::NEG_INFINITY, 3.0),
            Vec3::ONE,
        ];
        let s = [f32::NAN, 1.0, 2.0];
        let text = write_to_string("t", &p, &[[0, 1, 2]], &[], &[("s", &s)]).unwrap();
        let lower = text.to_lowercase();
        assert!(!lower.contains("nan") && !lower.contains("inf"));
        let parsed = parse(&text);
        assert_eq!(
            parsed.points,
            [
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(2.0, 0.0, 3.0),
                Vec3::ONE
            ]
        );
        assert_eq!(parsed.scalars[0].1, [0.0, 1.0, 2.0]);
    }

    #[test]
    fn titles_and_names_are_made_safe() {
        let p = [Vec3::ZERO];
        let v = [Vec3::X];
        let text = write_to_string(
            "first line\nsecond line",
            &p,
            &[],
            &[("von Mises%", &v), ("", &v)],
            &[],
        )
        .unwrap();
        let parsed = parse(&text);
        assert_eq!(parsed.title, "first line");
        assert_eq!(parsed.vectors[0].0, "von%20Mises%25");
        assert_eq!(parsed.vectors[1].0, "field");
        assert!(parsed.polygons.is_empty());
        let long = "é".repeat(200);
        let text = write_to_string(&long, &p, &[], &[], &[]).unwrap();
        let title = text.lines().nth(1).unwrap();
        assert!(title.len() <= 255 && title.chars().all(|c| c == 'é'));
        let text = write_to_string("", &[], &[], &[], &[]).unwrap();
        assert_eq!(parse(&text).title, "viscera");
    }

    #[test]
    fn bad_input_is_invalid_input() {
        let (p, t) = tetrahedron();
        let mut bad = t.clone();
        bad[2] = [1, 2, 4];
        let err = write_to_string("x", &p, &bad, &[], &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("triangle 2"), "{err}");

        let short = vec![Vec3::ZERO; 3];
        let err = write_to_string("x", &p, &t, &[("velocity", &short)], &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("\"velocity\""), "{err}");

        let long = vec![0.0; 5];
        let err = write_to_string("x", &p, &t, &[], &[("stress", &long)]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("\"stress\""), "{err}");

        // Nothing is written before the check fails.
        let mut buf = Vec::new();
        let r = write_vtk_polydata(&mut buf, "x", &p, &bad, &[], &[]);
        assert!(r.is_err() && buf.is_empty());
    }

    fn temp_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("viscera_vtk_test_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn world_surfaces_are_written_per_body() {
        let mesh = procedural::box_tets(Vec3::ZERO, Vec3::splat(0.04), [2, 2, 2]);
        let mut scene = SceneBuilder::new();
        let a = scene.solid("left lobe/1", &mesh, &Material::soft_tissue());
        scene.pin_where(a, |p| p.z < 1e-6);
        let shifted = procedural::box_tets(Vec3::new(0.1, 0.0, 0.0), Vec3::splat(0.04), [1, 1, 1]);
        let b = scene.solid("left lobe?1", &shifted, &Material::soft_tissue());
        scene.pin_where(b, |p| p.z < 1e-6);
        let desc = ToolDesc::grasper();
        let pose = ToolPose {
            position: Vec3::new(0.3, 0.0, 0.2),
            ..ToolPose::default()
        };
        scene.tool("grasper", &desc, pose);
        let (mut world, _) = scene.build().expect("valid scene");
        for _ in 0..3 {
            world.step();
        }
        let dir = temp_dir("bodies");
        let paths = write_world_surfaces(&dir, 7, &world).unwrap();
        let names: Vec<String> = paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "left_lobe_1_00007.vtk",
                "left_lobe_1_1_00007.vtk",
                "grasper_00007.vtk"
            ]
        );
        let nodes = world.nodes();
        for (path, body) in paths.iter().zip(&world.bodies()[..2]) {
            let parsed = parse(&std::fs::read_to_string(path).unwrap());
            let mut used: Vec<u32> = body.surface.iter().flatten().copied().collect();
            used.sort_unstable();
            used.dedup();
            assert_eq!(parsed.points.len(), used.len());
            assert_eq!(parsed.polygons.len(), body.surface.len());
            assert_eq!(parsed.vertices, 0);
            assert!(parsed.scalars.is_empty());
            // Local triangles map back to the world surface.
            for (local, world_tri) in parsed.polygons.iter().zip(&body.surface) {
                let back: Vec<u32> = local.iter().map(|&k| used[k as usize]).collect();
                assert_eq!(back.as_slice(), world_tri.as_slice());
            }
            let (dname, disp) = &parsed.vectors[0];
            let (vname, vel) = &parsed.vectors[1];
            assert_eq!(
                (dname.as_str(), vname.as_str()),
                ("displacement", "velocity")
            );
            let mut moving = false;
            for (k, &i) in used.iter().enumerate() {
                let i = i as usize;
                assert_eq!(parsed.points[k], nodes.positions[i]);
                assert_eq!(disp[k], nodes.positions[i] - nodes.rest_positions[i]);
                assert_eq!(vel[k], nodes.velocities[i]);
                moving |= vel[k] != Vec3::ZERO;
            }
            assert!(moving, "gravity should have moved the free nodes");
        }
        // The tool has no surface: its spheres are written as points with a radius.
        let tool = &world.tools()[0];
        let parsed = parse(&std::fs::read_to_string(&paths[2]).unwrap());
        assert_eq!(parsed.points.len(), desc.spheres.len());
        assert_eq!(parsed.vertices, desc.spheres.len());
        assert!(parsed.polygons.is_empty());
        assert_eq!(parsed.scalars[0].0, "radius");
        for (k, s) in desc.spheres.iter().enumerate() {
            assert_eq!(parsed.points[k], nodes.positions[tool.nodes[k] as usize]);
            assert_eq!(parsed.scalars[0].1[k], s.radius);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn file_stems_are_safe() {
        assert_eq!(super::file_stem("liver"), "liver");
        assert_eq!(
            super::file_stem("gall bladder (left)"),
            "gall_bladder__left_"
        );
        assert_eq!(super::file_stem("../etc/passwd"), "___etc_passwd");
        assert_eq!(super::file_stem(""), "body");
        assert_eq!(super::file_stem("Leber-ä_2"), "Leber-__2");
        assert_eq!(super::file_stem(&"x".repeat(100)).len(), 64);
    }
}
