//! The OSM XML that Lanelet2 maps are written in: nodes (points), ways (line strings and
//! polygons) and relations (lanelets, areas, regulatory elements), each with its tags. Only
//! what the rasterizer reads is kept; unknown elements and tags are skipped.

use std::collections::HashMap;

/// Tags of one element, as written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tags(Vec<(String, String)>);

impl Tags {
    pub fn get(&self, key: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// A point: `lat`/`lon` attributes [deg], Autoware's `local_x`/`local_y` tags [m] and `ele`
/// [m].
#[derive(Debug, Clone, PartialEq)]
pub struct OsmNode {
    pub lat_lon_deg: Option<(f64, f64)>,
    pub local_xy_m: Option<(f64, f64)>,
    pub ele_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct OsmWay {
    pub nodes: Vec<i64>,
    pub tags: Tags,
}

#[derive(Debug, Clone, PartialEq)]
pub struct OsmRelation {
    pub id: i64,
    /// Way members as (role, way id); node and relation members are not needed.
    pub ways: Vec<(String, i64)>,
    pub tags: Tags,
}

/// Every node, way and relation of one file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OsmDocument {
    pub nodes: HashMap<i64, OsmNode>,
    pub ways: HashMap<i64, OsmWay>,
    pub relations: Vec<OsmRelation>,
}

/// Why the XML is not a usable OSM document: the element and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct OsmError(pub String);

fn attribute<'a>(element: &roxmltree::Node<'a, '_>, name: &str) -> Result<&'a str, OsmError> {
    element.attribute(name).ok_or_else(|| {
        OsmError(format!(
            "<{}> at byte {} has no `{name}`",
            element.tag_name().name(),
            element.range().start
        ))
    })
}

fn number<T: std::str::FromStr>(what: &str, text: &str) -> Result<T, OsmError> {
    text.trim()
        .parse()
        .map_err(|_| OsmError(format!("{what} `{text}` is not a number")))
}

/// A finite float; `what` names it in the error.
fn finite(what: &str, text: &str) -> Result<f64, OsmError> {
    let value: f64 = number(what, text)?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(OsmError(format!("{what} `{text}` is not finite")))
    }
}

fn tags_of(element: &roxmltree::Node<'_, '_>) -> Result<Tags, OsmError> {
    element
        .children()
        .filter(|c| c.has_tag_name("tag"))
        .map(|tag| {
            Ok((
                attribute(&tag, "k")?.to_owned(),
                attribute(&tag, "v")?.to_owned(),
            ))
        })
        .collect::<Result<_, _>>()
        .map(Tags)
}

impl OsmDocument {
    /// Parses an `<osm>` document. `max_elements` bounds the XML nodes parsed, so a hostile
    /// file cannot make the parser allocate without end.
    pub fn parse(text: &str, max_elements: u32) -> Result<Self, OsmError> {
        let options = roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: max_elements,
            ..Default::default()
        };
        let xml = roxmltree::Document::parse_with_options(text, options)
            .map_err(|e| OsmError(format!("not XML: {e}")))?;
        let root = xml.root_element();
        if !root.has_tag_name("osm") {
            return Err(OsmError(format!(
                "the root element is <{}>, not <osm>",
                root.tag_name().name()
            )));
        }
        let mut doc = Self::default();
        for element in root.children().filter(|c| c.is_element()) {
            let id = || -> Result<i64, OsmError> {
                let what = format!("<{}> id", element.tag_name().name());
                number(&what, attribute(&element, "id")?)
            };
            match element.tag_name().name() {
                "node" => {
                    let id = id()?;
                    let what = |key: &str| format!("node {id} {key}");
                    let tags = tags_of(&element)?;
                    let lat_lon_deg = match (element.attribute("lat"), element.attribute("lon")) {
                        (Some(lat), Some(lon)) => {
                            Some((finite(&what("lat"), lat)?, finite(&what("lon"), lon)?))
                        }
                        _ => None,
                    };
                    let local_xy_m = match (tags.get("local_x"), tags.get("local_y")) {
                        (Some(x), Some(y)) => {
                            Some((finite(&what("local_x"), x)?, finite(&what("local_y"), y)?))
                        }
                        _ => None,
                    };
                    let ele_m = tags
                        .get("ele")
                        .map(|z| finite(&what("ele"), z))
                        .transpose()?;
                    doc.nodes.insert(
                        id,
                        OsmNode {
                            lat_lon_deg,
                            local_xy_m,
                            ele_m,
                        },
                    );
                }
                "way" => {
                    let id = id()?;
                    let nodes = element
                        .children()
                        .filter(|c| c.has_tag_name("nd"))
                        .map(|nd| number(&format!("way {id} node ref"), attribute(&nd, "ref")?))
                        .collect::<Result<_, _>>()?;
                    let tags = tags_of(&element)?;
                    doc.ways.insert(id, OsmWay { nodes, tags });
                }
                "relation" => {
                    let id = id()?;
                    let mut ways = Vec::new();
                    for member in element.children().filter(|c| c.has_tag_name("member")) {
                        if attribute(&member, "type")? == "way" {
                            let reference = attribute(&member, "ref")?;
                            let role = member.attribute("role").unwrap_or_default();
                            ways.push((
                                role.to_owned(),
                                number(&format!("relation {id} member ref"), reference)?,
                            ));
                        }
                    }
                    let tags = tags_of(&element)?;
                    doc.relations.push(OsmRelation { id, ways, tags });
                }
                _ => {}
            }
        }
        Ok(doc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_ways_and_relations_are_read_with_their_tags() {
        let doc = OsmDocument::parse(
            r#"<?xml version="1.0"?>
            <osm version="0.6">
              <node id="1" lat="49.0" lon="8.4"><tag k="ele" v="3.5"/></node>
              <node id="2" lat="49.1" lon="8.5">
                <tag k="local_x" v="10.0"/><tag k="local_y" v="-2.5"/>
              </node>
              <way id="10"><nd ref="1"/><nd ref="2"/><tag k="type" v="line_thin"/></way>
              <relation id="20">
                <member type="way" ref="10" role="left"/>
                <member type="node" ref="1" role="ref"/>
                <tag k="type" v="lanelet"/>
              </relation>
            </osm>"#,
            1000,
        )
        .unwrap();
        assert_eq!(doc.nodes[&1].lat_lon_deg, Some((49.0, 8.4)));
        assert_eq!(doc.nodes[&1].ele_m, Some(3.5));
        assert_eq!(doc.nodes[&2].local_xy_m, Some((10.0, -2.5)));
        assert_eq!(doc.ways[&10].nodes, vec![1, 2]);
        assert_eq!(doc.ways[&10].tags.get("type"), Some("line_thin"));
        assert_eq!(doc.relations[0].ways, vec![("left".to_owned(), 10)]);
    }

    #[test]
    fn malformed_documents_name_what_is_wrong() {
        let error = |text: &str| OsmDocument::parse(text, 50).unwrap_err().0;
        assert!(error("<osm><node id='x' lat='1' lon='2'/></osm>").contains("id `x`"));
        assert!(error("<osm><node id='1' lat='nan' lon='2'/></osm>").contains("not finite"));
        assert!(error("<osm><way id='1'><nd/></way></osm>").contains("no `ref`"));
        assert!(error("<gpx/>").contains("not <osm>"));
        assert!(error("<osm><node").contains("not XML"));
        let many = format!(
            "<osm>{}</osm>",
            "<node id='1' lat='0' lon='0'/>".repeat(100)
        );
        assert!(error(&many).contains("not XML"), "the element limit holds");
    }
}
