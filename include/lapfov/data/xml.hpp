#pragma once
// A small, dependency-free XML reader for annotation exports with a simple structure (CVAT's
// "images 1.1" XML): elements, attributes, text, comments, the <?xml ...?> declaration, CDATA and
// the five predefined entities plus numeric character references. No DTDs, no namespaces
// (a prefix stays part of the name).
//
//   lapfov::data::XmlElement root = lapfov::data::parse_xml(text, "annotations.xml");
//   for (const XmlElement* img : root.children_named("image")) { img->attr("name"); ... }
//
// Malformed input (unclosed or mismatched tags, bad attribute syntax, unknown entities, text
// after the root element) throws DataError "WHAT:LINE: ..." naming the line.
#include <map>
#include <string>
#include <vector>

namespace lapfov::data {

struct XmlElement {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::vector<XmlElement> children;
  std::string text;  ///< character data directly inside this element, concatenated
  int line = 0;      ///< line of the start tag (1-based), for error messages

  /// Attribute value; throws DataError "WHAT:LINE: <name> has no attribute 'key'".
  const std::string& attr(const std::string& key, const std::string& what) const;
  /// Attribute value or nullptr.
  const std::string* find_attr(const std::string& key) const;
  std::vector<const XmlElement*> children_named(const std::string& child_name) const;
  /// First descendant along a path of child names ("meta/task/labels"), nullptr if absent.
  const XmlElement* find_path(const std::string& path) const;
};

/// Parses a whole document and returns its root element. `what` names the source in errors.
XmlElement parse_xml(const std::string& text, const std::string& what);

}  // namespace lapfov::data
