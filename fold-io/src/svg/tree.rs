//! The SVG document as a flat arena of elements: parsed without recursion, walked without
//! recursion and dropped without recursion, however deeply the elements nest (a file of
//! 20,000 nested `<g>` is as safe as a flat one).

use crate::error::{Error, Result};
use xml::reader::{EventReader, ParserConfig, XmlEvent};

/// One element: its local name (`{foreign}name` outside the SVG namespace), its attributes
/// in the SVG namespace or none, its text and where it starts.
pub(crate) struct Node {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    /// Indices of the children in the [`Tree`], in document order.
    pub children: Vec<usize>,
    pub text: String,
    pub line: usize,
    pub column: usize,
}

impl Node {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Every element of the document in document (pre-)order; `root` is the `<svg>` element.
pub(crate) struct Tree {
    pub nodes: Vec<Node>,
    pub root: usize,
}

impl Tree {
    pub fn node(&self, i: usize) -> &Node {
        &self.nodes[i]
    }

    pub fn root(&self) -> &Node {
        &self.nodes[self.root]
    }
}

/// 1-based line and column of byte `byte` of `text`.
pub(crate) fn line_col(text: &str, byte: usize) -> (usize, usize) {
    let before = &text[..byte];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

const SVG_NS: &str = "http://www.w3.org/2000/svg";

/// Parses `text` into a [`Tree`]. Entity declarations are refused before the XML parser sees
/// them (no expansion, ever).
pub(crate) fn parse_tree(text: &str, file: &str) -> Result<Tree> {
    if let Some(pos) = text.find("<!ENTITY") {
        let (line, column) = line_col(text, pos);
        return Err(Error::Syntax {
            file: file.into(),
            line,
            column,
            message: "DOCTYPE with entity declarations refused (entities are never expanded)"
                .into(),
        });
    }
    let config = ParserConfig::new()
        .trim_whitespace(false)
        .cdata_to_characters(true)
        .ignore_comments(true);
    let mut reader = EventReader::new_with_config(text.as_bytes(), config);
    // Node 0 is the document; `open` holds the indices of the elements not yet closed.
    let mut nodes = vec![Node {
        name: "#document".into(),
        attrs: Vec::new(),
        children: Vec::new(),
        text: String::new(),
        line: 1,
        column: 1,
    }];
    let mut open = vec![0usize];
    loop {
        let ev = reader.next().map_err(|e| {
            let p = xml::common::Position::position(&e);
            Error::Syntax {
                file: file.into(),
                line: p.row as usize + 1,
                column: p.column as usize + 1,
                message: format!("malformed XML: {}", e.msg()),
            }
        })?;
        let pos = xml::common::Position::position(&reader);
        match ev {
            XmlEvent::StartElement {
                name, attributes, ..
            } => {
                let in_svg = name.namespace.as_deref().is_none_or(|ns| ns == SVG_NS);
                let local = if in_svg {
                    name.local_name
                } else {
                    format!("{{foreign}}{}", name.local_name)
                };
                let id = nodes.len();
                nodes.push(Node {
                    name: local,
                    attrs: attributes
                        .into_iter()
                        .filter(|a| {
                            a.name.namespace.is_none()
                                || a.name.namespace.as_deref() == Some(SVG_NS)
                        })
                        .map(|a| (a.name.local_name, a.value))
                        .collect(),
                    children: Vec::new(),
                    text: String::new(),
                    line: pos.row as usize + 1,
                    column: pos.column as usize + 1,
                });
                let parent = *open.last().unwrap_or(&0);
                nodes[parent].children.push(id);
                open.push(id);
            }
            // xml-rs balances elements; the document node is never popped.
            XmlEvent::EndElement { .. } if open.len() > 1 => {
                open.pop();
            }
            XmlEvent::Characters(s) | XmlEvent::CData(s) | XmlEvent::Whitespace(s) => {
                let top = *open.last().unwrap_or(&0);
                nodes[top].text.push_str(&s);
            }
            XmlEvent::EndDocument => break,
            _ => {}
        }
    }
    match nodes[0].children.iter().find(|&&c| nodes[c].name == "svg") {
        Some(&root) => Ok(Tree { nodes, root }),
        None => Err(Error::invalid(file, "no <svg> root element")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_flat() {
        let depth = 50_000;
        let text = format!(
            "<svg xmlns=\"{SVG_NS}\">{}<line/>{}</svg>",
            "<g>".repeat(depth),
            "</g>".repeat(depth)
        );
        let tree = parse_tree(&text, "deep.svg").unwrap();
        // svg, depth groups and the line, each the only child of the one before.
        assert_eq!(tree.nodes.len(), depth + 3);
        let mut at = tree.root;
        for _ in 0..=depth {
            assert_eq!(tree.node(at).children.len(), 1);
            at = tree.node(at).children[0];
        }
        assert_eq!(tree.node(at).name, "line");
    }
}
