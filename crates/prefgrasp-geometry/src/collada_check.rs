//! Checks Collada bytes before `mesh-loader` reads them (issue 35).
//!
//! `mesh-loader` 0.1.13's Collada reader trusts its input in places: it
//! asserts that an accessor fits its `<float_array>`
//! (`count * stride <= length`), indexes positions, normals, texture
//! coordinates and colours with the indices of `<p>` unchecked, stops on a
//! `todo!()` for a `VERTEX` input naming another mesh's `<vertices>`, loops
//! forever on a non-empty `<Name_array>`, divides by the primitive's index
//! stride (zero before any `<input>`), reserves memory for any `count`
//! attribute before it reads the values, and recurses once per nested
//! `<node>`. Each of those is a panic, an abort or a hang on a caller's
//! file. [`check`] reads the document the way `mesh-loader` does (the same
//! `roxmltree`, the same maps of sources, accessors and geometries, last
//! one wins) and refuses, with [`GeometryError::ColladaInvalid`] naming the
//! element and its line, every document that would reach one of them, so
//! `mesh-loader` only ever sees documents it reads without panicking.
//!
//! It refuses a little more than `mesh-loader` would read, where
//! `mesh-loader` misreads: polygons (`<polylist>`, `<polygons>`,
//! `<tristrips>`, `<trifans>`) with fewer than 3 vertices (it does not
//! advance past them, so every later polygon takes the wrong indices); an
//! `<input>` after a `<p>` (its index stride changes after the indices were
//! counted); input offsets above [`MAX_INPUT_OFFSET`]; elements nested
//! deeper than [`MAX_XML_DEPTH`]; UTF-32 text (which `mesh-loader` refuses
//! too).

use std::collections::HashMap;

use crate::error::{GeometryError, Result};

/// The largest `offset` of a primitive's `<input>`: offsets number the
/// inputs that share a `<p>`, a handful in real files.
pub const MAX_INPUT_OFFSET: u32 = 1024;

/// The deepest element nesting read (`mesh-loader` recurses per `<node>`).
pub const MAX_XML_DEPTH: usize = 256;

fn invalid(line: u32, element: &str, reason: impl Into<String>) -> GeometryError {
    GeometryError::ColladaInvalid {
        line,
        element: element.to_owned(),
        reason: reason.into(),
    }
}

fn parse_error(message: String) -> GeometryError {
    GeometryError::MeshParse {
        format: "Collada",
        message,
    }
}

fn line_of(node: roxmltree::Node<'_, '_>) -> u32 {
    node.document().text_pos_at(node.range().start).row
}

/// The text as `mesh-loader` decodes it: UTF-8 (with or without its byte
/// order mark) or UTF-16 with one.
fn decode(bytes: &[u8]) -> Result<std::borrow::Cow<'_, str>> {
    const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";
    let utf8 = |b| {
        std::str::from_utf8(b)
            .map(std::borrow::Cow::Borrowed)
            .map_err(|e| parse_error(format!("the text is not UTF-8: {e}")))
    };
    let utf16 = |b: &[u8], from: fn([u8; 2]) -> u16| {
        if !b.len().is_multiple_of(2) {
            return Err(parse_error("the UTF-16 text has an odd length".into()));
        }
        char::decode_utf16(b.chunks_exact(2).map(|c| from([c[0], c[1]])))
            .collect::<std::result::Result<String, _>>()
            .map(std::borrow::Cow::Owned)
            .map_err(|e| parse_error(format!("the text is not UTF-16: {e}")))
    };
    if let Some(rest) = bytes.strip_prefix(UTF8_BOM) {
        utf8(rest)
    } else if bytes.starts_with(b"\x00\x00\xFE\xFF") || bytes.starts_with(b"\xFF\xFE\x00\x00") {
        Err(parse_error("UTF-32 text is not read".into()))
    } else if let Some(rest) = bytes.strip_prefix(b"\xFE\xFF") {
        utf16(rest, u16::from_be_bytes)
    } else if let Some(rest) = bytes.strip_prefix(b"\xFF\xFE") {
        utf16(rest, u16::from_le_bytes)
    } else {
        utf8(bytes)
    }
}

fn is_ws(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | ' ')
}

/// An element's text as `mesh-loader` takes it (its first text child,
/// trimmed of XML white space).
fn text<'a>(node: roxmltree::Node<'a, '_>) -> &'a str {
    node.text().unwrap_or_default().trim_matches(is_ws)
}

fn attr_u32(node: roxmltree::Node<'_, '_>, name: &str, default: Option<u32>) -> Result<u32> {
    let element = node.tag_name().name();
    match node.attribute(name) {
        Some(v) => v.parse::<u32>().map_err(|e| {
            invalid(
                line_of(node),
                element,
                format!("attribute `{name}` = {v:?}: {e}"),
            )
        }),
        None => default.ok_or_else(|| {
            invalid(
                line_of(node),
                element,
                format!("the attribute `{name}` is missing"),
            )
        }),
    }
}

fn attr<'a>(node: roxmltree::Node<'a, '_>, name: &str) -> Result<&'a str> {
    node.attribute(name).ok_or_else(|| {
        invalid(
            line_of(node),
            node.tag_name().name(),
            format!("the attribute `{name}` is missing"),
        )
    })
}

/// A `#id` reference, as the id.
fn url<'a>(node: roxmltree::Node<'a, '_>, name: &str) -> Result<&'a str> {
    let v = attr(node, name)?;
    v.strip_prefix('#').ok_or_else(|| {
        invalid(
            line_of(node),
            node.tag_name().name(),
            format!("attribute `{name}` = {v:?} is not a `#id` reference"),
        )
    })
}

/// The first `limit` (all when `None`) unsigned integers of an element's
/// text.
fn ints(node: roxmltree::Node<'_, '_>, limit: Option<usize>) -> Result<Vec<u32>> {
    let mut out = Vec::new();
    for token in text(node).split(is_ws).filter(|t| !t.is_empty()) {
        if limit.is_some_and(|n| out.len() >= n) {
            break;
        }
        out.push(token.parse::<u32>().map_err(|e| {
            invalid(
                line_of(node),
                node.tag_name().name(),
                format!("{token:?} is not an index: {e}"),
            )
        })?);
    }
    Ok(out)
}

struct Array {
    float: bool,
    len: usize,
}

struct Accessor<'a> {
    count: u32,
    stride: u32,
    source: &'a str,
    params: Vec<&'a str>,
    line: u32,
}

#[derive(Clone, Copy)]
struct Input<'a> {
    source: &'a str,
    offset: u32,
}

#[derive(Default)]
struct Vertices<'a> {
    id: &'a str,
    position: Option<&'a str>,
    normal: Option<&'a str>,
    texcoord: Option<&'a str>,
    color: Option<&'a str>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Lines,
    Triangles,
    Polylist,
    /// `<polygons>`, `<tristrips>`, `<trifans>`, `<linestrips>`: one `<p>`
    /// per polygon.
    PerP {
        faces: bool,
    },
}

struct Primitive<'a> {
    kind: Kind,
    count: u32,
    vcount: Vec<u32>,
    p: Vec<u32>,
    stride: u32,
    vertex: Option<Input<'a>>,
    normal: Option<Input<'a>>,
    color: Option<Input<'a>>,
    /// Sorted by `set`, as `mesh-loader` does.
    texcoord: Vec<(u32, Input<'a>)>,
    line: u32,
    element: &'a str,
}

struct Mesh<'a> {
    vertices: Vertices<'a>,
    primitives: Vec<Primitive<'a>>,
}

#[derive(Default)]
struct Doc<'a> {
    arrays: HashMap<&'a str, Array>,
    accessors: HashMap<&'a str, Accessor<'a>>,
    geometries: HashMap<&'a str, Mesh<'a>>,
}

/// Refuses Collada bytes that `mesh-loader` would panic, abort or hang on
/// (see the [module docs](self)).
///
/// # Errors
/// [`GeometryError::MeshParse`] for text that is not UTF-8 or UTF-16, or
/// not XML; [`GeometryError::ColladaInvalid`] naming the element, its line
/// and what is wrong.
pub(crate) fn check(bytes: &[u8]) -> Result<()> {
    let text = decode(bytes)?;
    let xml =
        roxmltree::Document::parse(&text).map_err(|e| parse_error(format!("not XML: {e}")))?;
    check_depth(&xml)?;
    let root = xml.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Err(invalid(
            line_of(root),
            root.tag_name().name(),
            "the root element is not <COLLADA>",
        ));
    }
    let mut doc = Doc::default();
    for lib in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == "library_geometries")
    {
        for geometry in lib
            .children()
            .filter(|n| n.is_element() && n.tag_name().name() == "geometry")
        {
            read_geometry(&mut doc, geometry)?;
        }
    }
    for (id, mesh) in &doc.geometries {
        for prim in &mesh.primitives {
            check_primitive(&doc, id, mesh, prim)?;
        }
    }
    Ok(())
}

fn check_depth(xml: &roxmltree::Document<'_>) -> Result<()> {
    let mut stack = vec![(xml.root(), 0usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_XML_DEPTH {
            return Err(invalid(
                line_of(node),
                node.tag_name().name(),
                format!("elements nest deeper than {MAX_XML_DEPTH}"),
            ));
        }
        stack.extend(
            node.children()
                .filter(|n| n.is_element())
                .map(|n| (n, depth + 1)),
        );
    }
    Ok(())
}

fn read_geometry<'a>(doc: &mut Doc<'a>, node: roxmltree::Node<'a, '_>) -> Result<()> {
    let id = attr(node, "id")?;
    let mut mesh = None;
    for child in node.children().filter(|n| n.is_element()) {
        match child.tag_name().name() {
            "mesh" => mesh = Some(read_mesh(doc, child)?),
            // mesh-loader skips the geometry (its sources stay read)
            "convex_mesh" | "spline" | "brep" => return Ok(()),
            _ => {}
        }
    }
    let mesh = mesh.ok_or_else(|| invalid(line_of(node), "geometry", "no <mesh> in it"))?;
    doc.geometries.insert(id, mesh);
    Ok(())
}

fn read_mesh<'a>(doc: &mut Doc<'a>, node: roxmltree::Node<'a, '_>) -> Result<Mesh<'a>> {
    let mut vertices = None;
    let mut primitives = Vec::new();
    for child in node.children().filter(|n| n.is_element()) {
        let name = child.tag_name().name();
        match name {
            "source" => read_source(doc, child)?,
            "vertices" => vertices = Some(read_vertices(child)?),
            "lines" => primitives.push(read_primitive(child, Kind::Lines)?),
            "triangles" => primitives.push(read_primitive(child, Kind::Triangles)?),
            "polylist" => primitives.push(read_primitive(child, Kind::Polylist)?),
            "linestrips" => primitives.push(read_primitive(child, Kind::PerP { faces: false })?),
            "polygons" | "tristrips" | "trifans" => {
                primitives.push(read_primitive(child, Kind::PerP { faces: true })?);
            }
            _ => {}
        }
    }
    let vertices = vertices.ok_or_else(|| invalid(line_of(node), "mesh", "no <vertices> in it"))?;
    Ok(Mesh {
        vertices,
        primitives,
    })
}

fn read_source<'a>(doc: &mut Doc<'a>, node: roxmltree::Node<'a, '_>) -> Result<()> {
    let id = attr(node, "id")?;
    let mut array = None;
    let mut accessor = None;
    for child in node.children().filter(|n| n.is_element()) {
        let name = child.tag_name().name();
        match name {
            "float_array" | "IDREF_array" | "Name_array" => {
                let array_id = attr(child, "id")?;
                let count = attr_u32(child, "count", None)?;
                let content = text(child);
                let float = name == "float_array";
                if !content.is_empty() && !float && count > 0 {
                    // mesh-loader 0.1.13's string array reader never
                    // advances: it loops forever
                    return Err(invalid(
                        line_of(child),
                        name,
                        "a non-empty string array is not read",
                    ));
                }
                if float && count as usize > content.len() {
                    // mesh-loader reserves `count` floats before reading
                    return Err(invalid(
                        line_of(child),
                        name,
                        format!(
                            "count {count} is more values than its {} characters can hold",
                            content.len()
                        ),
                    ));
                }
                let len = if float && !content.is_empty() {
                    count as usize
                } else {
                    0
                };
                array = Some((array_id, Array { float, len }));
            }
            "technique_common" => {
                for acc in child
                    .children()
                    .filter(|n| n.is_element() && n.tag_name().name() == "accessor")
                {
                    accessor = Some(Accessor {
                        count: attr_u32(acc, "count", None)?,
                        stride: attr_u32(acc, "stride", Some(1))?,
                        source: url(acc, "source")?,
                        params: acc
                            .children()
                            .filter(|n| n.is_element() && n.tag_name().name() == "param")
                            .map(|p| attr(p, "type"))
                            .collect::<Result<_>>()?,
                        line: line_of(acc),
                    });
                }
            }
            _ => {}
        }
    }
    if let Some(acc) = accessor {
        doc.accessors.insert(id, acc);
    }
    if let Some((array_id, a)) = array {
        doc.arrays.insert(array_id, a);
    }
    Ok(())
}

fn read_vertices<'a>(node: roxmltree::Node<'a, '_>) -> Result<Vertices<'a>> {
    let mut v = Vertices {
        id: attr(node, "id")?,
        ..Vertices::default()
    };
    for input in node
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == "input")
    {
        let source = url(input, "source")?;
        match attr(input, "semantic")? {
            "POSITION" => v.position = Some(source),
            "NORMAL" => v.normal = Some(source),
            "TEXCOORD" => v.texcoord = Some(source),
            "COLOR" => v.color = Some(source),
            _ => {}
        }
    }
    Ok(v)
}

fn read_primitive<'a>(node: roxmltree::Node<'a, '_>, kind: Kind) -> Result<Primitive<'a>> {
    let element = node.tag_name().name();
    let line = line_of(node);
    let count = attr_u32(node, "count", None)?;
    let mut prim = Primitive {
        kind,
        count,
        vcount: Vec::new(),
        p: Vec::new(),
        stride: 0,
        vertex: None,
        normal: None,
        color: None,
        texcoord: Vec::new(),
        line,
        element,
    };
    let mut seen_p = false;
    for child in node.children().filter(|n| n.is_element()) {
        match child.tag_name().name() {
            "input" => {
                if seen_p {
                    return Err(invalid(
                        line_of(child),
                        "input",
                        format!("an <input> after the <p> of <{element}>"),
                    ));
                }
                let offset = attr_u32(child, "offset", None)?;
                if offset > MAX_INPUT_OFFSET {
                    return Err(invalid(
                        line_of(child),
                        "input",
                        format!("offset {offset} is above {MAX_INPUT_OFFSET}"),
                    ));
                }
                let set = attr_u32(child, "set", Some(0))?;
                let input = Input {
                    source: url(child, "source")?,
                    offset,
                };
                prim.stride = prim.stride.max(offset + 1);
                match attr(child, "semantic")? {
                    "VERTEX" if set == 0 => prim.vertex = Some(input),
                    "NORMAL" if set == 0 => prim.normal = Some(input),
                    "COLOR" => prim.color = Some(input),
                    "TEXCOORD" => prim.texcoord.push((set, input)),
                    _ => {}
                }
            }
            "vcount" if kind == Kind::Polylist && count > 0 => {
                if count as usize > text(child).len() {
                    return Err(invalid(
                        line_of(child),
                        "vcount",
                        format!("count {count} is more values than the text holds"),
                    ));
                }
                prim.vcount = ints(child, Some(count as usize))?;
                if prim.vcount.len() < count as usize {
                    return Err(invalid(
                        line_of(child),
                        "vcount",
                        format!("{} values, count is {count}", prim.vcount.len()),
                    ));
                }
                if let Some(k) = prim.vcount.iter().position(|&n| n < 3) {
                    return Err(invalid(
                        line_of(child),
                        "vcount",
                        format!(
                            "polygon {k} has {} vertices; at least 3 are read",
                            prim.vcount[k]
                        ),
                    ));
                }
            }
            "p" if count > 0 => {
                seen_p = true;
                read_p(&mut prim, child)?;
            }
            _ => {}
        }
    }
    prim.texcoord.sort_by_key(|(set, _)| *set);
    Ok(prim)
}

fn read_p<'a>(prim: &mut Primitive<'a>, node: roxmltree::Node<'a, '_>) -> Result<()> {
    let line = line_of(node);
    let stride = u64::from(prim.stride);
    let chars = text(node).len() as u64;
    match prim.kind {
        Kind::Lines | Kind::Triangles | Kind::Polylist => {
            let vertices = match prim.kind {
                Kind::Lines => 2 * u64::from(prim.count),
                Kind::Triangles => 3 * u64::from(prim.count),
                _ => prim.vcount.iter().map(|&n| u64::from(n)).sum(),
            };
            // mesh-loader reserves this many indices before reading them
            if vertices * stride > chars {
                return Err(invalid(
                    line,
                    "p",
                    format!(
                        "{vertices} vertices × {stride} inputs is more indices than its {chars} characters hold"
                    ),
                ));
            }
            prim.p = ints(node, None)?;
        }
        Kind::PerP { faces } => {
            if prim.stride == 0 {
                return Err(invalid(
                    line,
                    "p",
                    format!("a <p> before any <input> of <{}>", prim.element),
                ));
            }
            let document = node.document().input_text().len() as u64;
            if prim.vcount.is_empty() && u64::from(prim.count) > document {
                // mesh-loader reserves `count` polygons
                return Err(invalid(
                    line,
                    prim.element,
                    format!(
                        "count {} is more polygons than the {document} characters of the document hold",
                        prim.count
                    ),
                ));
            }
            let values = ints(node, None)?;
            let added = values.len() as u64;
            if !added.is_multiple_of(stride) {
                return Err(invalid(
                    line,
                    "p",
                    format!("{added} indices are not a multiple of the {stride} inputs"),
                ));
            }
            let n = added / stride;
            if faces && n < 3 {
                return Err(invalid(
                    line,
                    "p",
                    format!("a polygon of {n} vertices; at least 3 are read"),
                ));
            }
            prim.vcount.push(u32::try_from(n).unwrap_or(u32::MAX));
            prim.p.extend(values);
        }
    }
    Ok(())
}

/// The number of values an attribute's accessor gives (`None`: the
/// attribute is not read, as `mesh-loader` skips it), after checking the
/// accessor fits its array.
fn attribute_len(
    doc: &Doc<'_>,
    what: &str,
    source: Option<&str>,
    min_stride: u32,
    prim: &Primitive<'_>,
) -> Result<Option<usize>> {
    let Some(source) = source else {
        return Ok(None);
    };
    let acc = doc.accessors.get(source).ok_or_else(|| {
        invalid(
            prim.line,
            prim.element,
            format!("the {what} source `#{source}` has no accessor"),
        )
    })?;
    let array = doc.arrays.get(acc.source).ok_or_else(|| {
        invalid(
            acc.line,
            "accessor",
            format!("its array `#{}` does not exist", acc.source),
        )
    })?;
    if !array.float {
        return Err(invalid(
            acc.line,
            "accessor",
            format!("its array `#{}` is not a <float_array>", acc.source),
        ));
    }
    if acc.stride < min_stride
        || acc.params.len() < min_stride as usize
        || acc.params.iter().any(|t| *t != "float")
    {
        return Ok(None);
    }
    let needed = u64::from(acc.count) * u64::from(acc.stride);
    if needed > array.len as u64 {
        return Err(invalid(
            acc.line,
            "accessor",
            format!(
                "count {} × stride {} = {needed} values, its array `#{}` has {}",
                acc.count, acc.stride, acc.source, array.len
            ),
        ));
    }
    if what == "texture coordinate" {
        // mesh-loader reads every chunk of the array, the last one too
        let rest = array.len % acc.stride as usize;
        if rest == 1 {
            return Err(invalid(
                acc.line,
                "accessor",
                format!("its array `#{}` ends in a lone value", acc.source),
            ));
        }
        return Ok(Some(array.len.div_ceil(acc.stride as usize)));
    }
    if acc.count == 0 {
        return Err(invalid(
            acc.line,
            "accessor",
            format!("a {what} accessor of count 0"),
        ));
    }
    Ok(Some(acc.count as usize))
}

fn check_primitive(doc: &Doc<'_>, id: &str, mesh: &Mesh<'_>, prim: &Primitive<'_>) -> Result<()> {
    let Some(vertex) = prim.vertex else {
        // no VERTEX input: mesh-loader reads nothing of it
        return Ok(());
    };
    if vertex.source != mesh.vertices.id {
        return Err(invalid(
            prim.line,
            prim.element,
            format!(
                "its VERTEX input names `#{}`, not the <vertices> `{}` of geometry `{id}`",
                vertex.source, mesh.vertices.id
            ),
        ));
    }
    let v = &mesh.vertices;
    let stride = prim.stride as usize;
    let polygon_vertices: u64 = match prim.kind {
        Kind::Lines | Kind::PerP { faces: false } => 0,
        Kind::Triangles => 3 * u64::from(prim.count),
        Kind::Polylist | Kind::PerP { faces: true } => {
            prim.vcount.iter().map(|&n| u64::from(n)).sum()
        }
    };
    let faces = matches!(
        prim.kind,
        Kind::Triangles | Kind::Polylist | Kind::PerP { faces: true }
    );
    if faces && polygon_vertices * stride as u64 != prim.p.len() as u64 {
        return Err(invalid(
            prim.line,
            prim.element,
            format!(
                "{polygon_vertices} polygon vertices × {stride} inputs need {} indices, <p> gives {}",
                polygon_vertices * stride as u64,
                prim.p.len()
            ),
        ));
    }
    let positions = attribute_len(doc, "position", v.position, 3, prim)?;
    let normals = attribute_len(
        doc,
        "normal",
        prim.normal.map(|i| i.source).or(v.normal),
        3,
        prim,
    )?;
    let texcoords = attribute_len(
        doc,
        "texture coordinate",
        prim.texcoord.first().map(|(_, i)| i.source).or(v.texcoord),
        2,
        prim,
    )?;
    let colors = attribute_len(
        doc,
        "colour",
        prim.color.map(|i| i.source).or(v.color),
        3,
        prim,
    )?;
    if polygon_vertices == 0 {
        return Ok(());
    }
    let positions = positions.ok_or_else(|| {
        invalid(
            prim.line,
            prim.element,
            "its positions are not three floats per vertex (an accessor of stride and params X, Y, Z)",
        )
    })?;
    let offset_of = |own: Option<Input<'_>>, shared: Option<&str>| {
        own.map(|i| i.offset).or(shared.map(|_| vertex.offset))
    };
    let checks = [
        ("position", Some(positions), Some(vertex.offset)),
        ("normal", normals, offset_of(prim.normal, v.normal)),
        (
            "texture coordinate",
            texcoords.filter(|&n| n > 0),
            offset_of(prim.texcoord.first().map(|(_, i)| *i), v.texcoord),
        ),
        ("colour", colors, offset_of(prim.color, v.color)),
    ];
    for (what, len, offset) in checks {
        let (Some(len), Some(offset)) = (len, offset) else {
            continue;
        };
        let offset = offset as usize;
        if let Some((k, &i)) = prim
            .p
            .iter()
            .skip(offset)
            .step_by(stride)
            .enumerate()
            .find(|(_, i)| **i as usize >= len)
        {
            return Err(invalid(
                prim.line,
                prim.element,
                format!("polygon vertex {k} takes {what} {i}, there are {len}"),
            ));
        }
    }
    Ok(())
}
