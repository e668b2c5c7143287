#include "lapfov/data/xml.hpp"

#include <cctype>

#include "lapfov/data/errors.hpp"

namespace lapfov::data {

const std::string* XmlElement::find_attr(const std::string& key) const {
  const auto it = attrs.find(key);
  return it == attrs.end() ? nullptr : &it->second;
}

const std::string& XmlElement::attr(const std::string& key, const std::string& what) const {
  const std::string* v = find_attr(key);
  if (!v)
    throw DataError(what + ":" + std::to_string(line) + ": <" + name + "> has no attribute '" +
                    key + "'");
  return *v;
}

std::vector<const XmlElement*> XmlElement::children_named(const std::string& child_name) const {
  std::vector<const XmlElement*> out;
  for (const auto& c : children)
    if (c.name == child_name) out.push_back(&c);
  return out;
}

const XmlElement* XmlElement::find_path(const std::string& path) const {
  const XmlElement* cur = this;
  size_t start = 0;
  while (cur && start <= path.size()) {
    const size_t slash = path.find('/', start);
    const std::string part =
        path.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    const XmlElement* next = nullptr;
    for (const auto& c : cur->children)
      if (c.name == part) {
        next = &c;
        break;
      }
    cur = next;
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return cur;
}

namespace {

class Parser {
 public:
  Parser(const std::string& text, const std::string& what) : s_(text), what_(what) {}

  XmlElement document() {
    skip_misc();
    if (at_end() || s_[pos_] != '<') fail("expected the root element");
    XmlElement root = element();
    skip_misc();
    if (!at_end()) fail("content after the root element </" + root.name + ">");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) const {
    throw DataError(what_ + ":" + std::to_string(line_) + ": malformed XML: " + msg);
  }
  bool at_end() const { return pos_ >= s_.size(); }
  bool starts_with(const char* lit) const {
    return s_.compare(pos_, std::char_traits<char>::length(lit), lit) == 0;
  }
  void advance(size_t n) {
    for (size_t i = 0; i < n && pos_ < s_.size(); ++i, ++pos_)
      if (s_[pos_] == '\n') ++line_;
  }
  void skip_to(const char* terminator, const std::string& what) {
    const size_t end = s_.find(terminator, pos_);
    if (end == std::string::npos) fail("unterminated " + what);
    advance(end - pos_ + std::char_traits<char>::length(terminator));
  }
  void skip_space() {
    while (!at_end() && std::isspace(static_cast<unsigned char>(s_[pos_]))) advance(1);
  }
  // Whitespace, comments, processing instructions and a DOCTYPE outside the root element.
  void skip_misc() {
    for (;;) {
      skip_space();
      if (starts_with("<?")) {
        skip_to("?>", "processing instruction");
      } else if (starts_with("<!--")) {
        skip_to("-->", "comment");
      } else if (starts_with("<!DOCTYPE")) {
        skip_to(">", "DOCTYPE");
      } else {
        return;
      }
    }
  }
  static bool name_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
           c == ':';
  }
  std::string name() {
    const size_t start = pos_;
    while (!at_end() && name_char(s_[pos_])) advance(1);
    if (pos_ == start) fail("expected a name");
    return s_.substr(start, pos_ - start);
  }
  // Decodes entities in s_[begin, end).
  std::string decode(size_t begin, size_t end) const {
    std::string out;
    out.reserve(end - begin);
    for (size_t i = begin; i < end; ++i) {
      if (s_[i] != '&') {
        out += s_[i];
        continue;
      }
      const size_t semi = s_.find(';', i);
      if (semi == std::string::npos || semi >= end) fail("'&' without ';'");
      const std::string ent = s_.substr(i + 1, semi - i - 1);
      if (ent == "amp")
        out += '&';
      else if (ent == "lt")
        out += '<';
      else if (ent == "gt")
        out += '>';
      else if (ent == "quot")
        out += '"';
      else if (ent == "apos")
        out += '\'';
      else if (ent.size() > 1 && ent[0] == '#') {
        unsigned long cp = 0;
        try {
          cp = ent[1] == 'x' ? std::stoul(ent.substr(2), nullptr, 16) : std::stoul(ent.substr(1));
        } catch (const std::exception&) {
          fail("bad character reference &" + ent + ";");
        }
        // UTF-8 encoding of the code point.
        if (cp < 0x80) {
          out += static_cast<char>(cp);
        } else if (cp < 0x800) {
          out += static_cast<char>(0xC0 | (cp >> 6));
          out += static_cast<char>(0x80 | (cp & 0x3F));
        } else if (cp < 0x10000) {
          out += static_cast<char>(0xE0 | (cp >> 12));
          out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
          out += static_cast<char>(0x80 | (cp & 0x3F));
        } else {
          out += static_cast<char>(0xF0 | (cp >> 18));
          out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
          out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
          out += static_cast<char>(0x80 | (cp & 0x3F));
        }
      } else {
        fail("unknown entity &" + ent + ";");
      }
      i = semi;
    }
    return out;
  }
  XmlElement element() {
    XmlElement e;
    e.line = line_;
    advance(1);  // '<'
    e.name = name();
    for (;;) {
      skip_space();
      if (at_end()) fail("unterminated start tag <" + e.name + ">");
      if (starts_with("/>")) {
        advance(2);
        return e;
      }
      if (s_[pos_] == '>') {
        advance(1);
        break;
      }
      const std::string key = name();
      skip_space();
      if (at_end() || s_[pos_] != '=')
        fail("attribute '" + key + "' of <" + e.name + "> has no value");
      advance(1);
      skip_space();
      if (at_end() || (s_[pos_] != '"' && s_[pos_] != '\''))
        fail("attribute '" + key + "' of <" + e.name + "> is not quoted");
      const char q = s_[pos_];
      const size_t close = s_.find(q, pos_ + 1);
      if (close == std::string::npos) fail("unterminated attribute '" + key + "'");
      if (s_.find('<', pos_ + 1) < close) fail("'<' inside attribute '" + key + "'");
      const std::string value = decode(pos_ + 1, close);
      advance(close + 1 - pos_);
      if (!e.attrs.emplace(key, value).second)
        fail("attribute '" + key + "' repeated in <" + e.name + ">");
    }
    // Content up to the matching end tag.
    for (;;) {
      if (at_end())
        fail("element <" + e.name + "> (line " + std::to_string(e.line) + ") is not closed");
      if (starts_with("</")) {
        advance(2);
        const std::string closing = name();
        skip_space();
        if (at_end() || s_[pos_] != '>') fail("unterminated end tag </" + closing + ">");
        advance(1);
        if (closing != e.name)
          fail("</" + closing + "> closes <" + e.name + "> (line " + std::to_string(e.line) + ")");
        return e;
      }
      if (starts_with("<!--")) {
        skip_to("-->", "comment");
      } else if (starts_with("<![CDATA[")) {
        advance(9);
        const size_t end = s_.find("]]>", pos_);
        if (end == std::string::npos) fail("unterminated CDATA section");
        e.text += s_.substr(pos_, end - pos_);
        advance(end - pos_ + 3);
      } else if (starts_with("<?")) {
        skip_to("?>", "processing instruction");
      } else if (s_[pos_] == '<') {
        e.children.push_back(element());
      } else {
        const size_t lt = s_.find('<', pos_);
        const size_t end = lt == std::string::npos ? s_.size() : lt;
        e.text += decode(pos_, end);
        advance(end - pos_);
      }
    }
  }

  const std::string& s_;
  const std::string& what_;
  size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

XmlElement parse_xml(const std::string& text, const std::string& what) {
  return Parser(text, what).document();
}

}  // namespace lapfov::data
