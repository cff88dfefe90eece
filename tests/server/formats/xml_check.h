// Test helper: a small XML 1.0 well-formedness parser (no DTDs, no
// processing instructions other than the XML declaration), used to check the
// GPX writer without depending on an XML library. It checks: one root
// element, matching tags, quoted attributes without duplicates, only the five
// predefined entities and numeric character references, no "<" or "]]>" in
// text, valid UTF-8 without forbidden control characters, and that every
// namespace prefix used is declared on the element or an ancestor.
#pragma once

#include <cctype>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace seamnav::formats::testing {

struct XmlElement {
  std::string name;                                             // qualified, "seamnav:mode"
  std::vector<std::pair<std::string, std::string>> attributes;  // values unescaped
  std::vector<XmlElement> children;
  std::string text;  // concatenated character data, unescaped

  const std::string* Attr(std::string_view n) const {
    for (const auto& [k, v] : attributes) {
      if (k == n) return &v;
    }
    return nullptr;
  }
  const XmlElement* Child(std::string_view n) const {
    for (const XmlElement& c : children) {
      if (c.name == n) return &c;
    }
    return nullptr;
  }
  std::vector<const XmlElement*> Children(std::string_view n) const {
    std::vector<const XmlElement*> out;
    for (const XmlElement& c : children) {
      if (c.name == n) out.push_back(&c);
    }
    return out;
  }
};

class XmlChecker {
 public:
  // The root element, or nullopt with error() set.
  std::optional<XmlElement> Parse(std::string_view s) {
    s_ = s;
    pos_ = 0;
    if (!CheckChars()) return std::nullopt;
    if (s_.substr(0, 5) == "<?xml") {
      const size_t end = s_.find("?>");
      if (end == std::string_view::npos) return Fail("unterminated XML declaration");
      pos_ = end + 2;
    }
    SkipMisc();
    if (!Peek('<')) return Fail("no root element");
    XmlElement root;
    if (!Element(&root, {}, 0)) return std::nullopt;
    SkipMisc();
    if (pos_ != s_.size()) return Fail("content after the root element");
    return root;
  }
  const std::string& error() const { return error_; }

 private:
  using Prefixes = std::map<std::string, std::string>;

  std::nullopt_t Fail(const std::string& what) {
    if (error_.empty()) error_ = what + " at byte " + std::to_string(pos_);
    return std::nullopt;
  }
  bool Error(const std::string& what) {
    Fail(what);
    return false;
  }
  bool Peek(char c) const { return pos_ < s_.size() && s_[pos_] == c; }
  bool Starts(std::string_view t) const { return s_.substr(pos_, t.size()) == t; }
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  void SkipSpace() {
    while (pos_ < s_.size() && IsSpace(s_[pos_])) ++pos_;
  }
  static bool NameStart(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' ||
           static_cast<unsigned char>(c) >= 0x80;
  }
  static bool NameChar(char c) {
    return NameStart(c) || (c >= '0' && c <= '9') || c == '-' || c == '.';
  }

  bool CheckChars() {
    for (size_t i = 0; i < s_.size();) {
      const auto c = static_cast<unsigned char>(s_[i]);
      if (c < 0x80) {
        if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') {
          pos_ = i;
          return Error("forbidden control character");
        }
        ++i;
        continue;
      }
      size_t len = (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 0;
      uint32_t cp = len == 2 ? (c & 0x1F) : len == 3 ? (c & 0x0F) : (c & 0x07);
      bool ok = len > 0 && i + len <= s_.size();
      for (size_t k = 1; ok && k < len; ++k) {
        const auto cc = static_cast<unsigned char>(s_[i + k]);
        ok = (cc & 0xC0) == 0x80;
        cp = (cp << 6) | (cc & 0x3F);
      }
      const uint32_t min = len == 2 ? 0x80 : len == 3 ? 0x800 : 0x10000;
      ok = ok && cp >= min && cp <= 0x10FFFF && !(cp >= 0xD800 && cp <= 0xDFFF) && cp != 0xFFFE &&
           cp != 0xFFFF;
      if (!ok) {
        pos_ = i;
        return Error("invalid UTF-8 or forbidden character");
      }
      i += len;
    }
    return true;
  }

  void SkipMisc() {
    for (;;) {
      SkipSpace();
      if (Starts("<!--")) {
        const size_t end = s_.find("-->", pos_ + 4);
        if (end == std::string_view::npos) {
          pos_ = s_.size();
          Fail("unterminated comment");
          return;
        }
        pos_ = end + 3;
        continue;
      }
      return;
    }
  }

  bool Name(std::string* out) {
    if (pos_ >= s_.size() || !NameStart(s_[pos_])) return Error("expected a name");
    const size_t start = pos_;
    while (pos_ < s_.size() && NameChar(s_[pos_])) ++pos_;
    *out = std::string(s_.substr(start, pos_ - start));
    return true;
  }

  // After '&': a predefined entity or character reference, appended unescaped.
  bool Reference(std::string* out) {
    const size_t semi = s_.find(';', pos_);
    if (semi == std::string_view::npos || semi - pos_ > 10) return Error("bad reference");
    const std::string_view ref = s_.substr(pos_, semi - pos_);
    pos_ = semi + 1;
    if (ref == "amp") return *out += '&', true;
    if (ref == "lt") return *out += '<', true;
    if (ref == "gt") return *out += '>', true;
    if (ref == "quot") return *out += '"', true;
    if (ref == "apos") return *out += '\'', true;
    if (ref.size() >= 2 && ref[0] == '#') {
      const bool hex = ref[1] == 'x';
      const std::string digits(ref.substr(hex ? 2 : 1));
      if (digits.empty()) return Error("bad character reference");
      for (char c : digits) {
        if (!(hex ? std::isxdigit(static_cast<unsigned char>(c))
                  : std::isdigit(static_cast<unsigned char>(c)))) {
          return Error("bad character reference");
        }
      }
      const unsigned long cp = std::stoul(digits, nullptr, hex ? 16 : 10);
      const bool ok = cp == 0x9 || cp == 0xA || cp == 0xD || (cp >= 0x20 && cp <= 0xD7FF) ||
                      (cp >= 0xE000 && cp <= 0xFFFD) || (cp >= 0x10000 && cp <= 0x10FFFF);
      if (!ok) return Error("character reference to a forbidden character");
      if (cp < 0x80) {
        *out += static_cast<char>(cp);
      } else {
        *out += "?";  // non-ASCII references are not needed by the tests
      }
      return true;
    }
    return Error("undefined entity &" + std::string(ref) + ";");
  }

  bool CheckPrefix(const std::string& name, const Prefixes& prefixes) {
    const size_t colon = name.find(':');
    if (colon == std::string::npos) return true;
    const std::string prefix = name.substr(0, colon);
    if (prefix == "xmlns" || prefix == "xml") return true;
    if (prefixes.count(prefix) == 0) return Error("undeclared namespace prefix " + prefix);
    return true;
  }

  bool Element(XmlElement* e, Prefixes prefixes, int depth) {
    if (depth > 64) return Error("too deep");
    ++pos_;  // '<'
    if (!Name(&e->name)) return false;
    for (;;) {
      const bool spaced = pos_ < s_.size() && IsSpace(s_[pos_]);
      SkipSpace();
      if (Starts("/>") || Peek('>')) break;
      if (!spaced) return Error("expected a space before an attribute");
      std::string key;
      if (!Name(&key)) return false;
      SkipSpace();
      if (!Peek('=')) return Error("expected '='");
      ++pos_;
      SkipSpace();
      if (!Peek('"') && !Peek('\'')) return Error("unquoted attribute value");
      const char quote = s_[pos_++];
      std::string value;
      while (pos_ < s_.size() && s_[pos_] != quote) {
        const char c = s_[pos_];
        if (c == '<') return Error("'<' in an attribute value");
        if (c == '&') {
          ++pos_;
          if (!Reference(&value)) return false;
          continue;
        }
        value += c;
        ++pos_;
      }
      if (!Peek(quote)) return Error("unterminated attribute value");
      ++pos_;
      if (e->Attr(key) != nullptr) return Error("duplicate attribute " + key);
      if (key.rfind("xmlns:", 0) == 0) prefixes[key.substr(6)] = value;
      e->attributes.emplace_back(std::move(key), std::move(value));
    }
    if (!CheckPrefix(e->name, prefixes)) return false;
    for (const auto& [k, v] : e->attributes) {
      if (!CheckPrefix(k, prefixes)) return false;
    }
    if (Starts("/>")) {
      pos_ += 2;
      return true;
    }
    ++pos_;  // '>'
    for (;;) {
      if (pos_ >= s_.size()) return Error("unterminated element " + e->name);
      if (Starts("</")) {
        pos_ += 2;
        std::string end;
        if (!Name(&end)) return false;
        if (end != e->name) return Error("</" + end + "> closes <" + e->name + ">");
        SkipSpace();
        if (!Peek('>')) return Error("expected '>'");
        ++pos_;
        return true;
      }
      if (Starts("<!--")) {
        const size_t end = s_.find("-->", pos_ + 4);
        if (end == std::string_view::npos) return Error("unterminated comment");
        pos_ = end + 3;
        continue;
      }
      if (Starts("<![CDATA[")) {
        const size_t end = s_.find("]]>", pos_);
        if (end == std::string_view::npos) return Error("unterminated CDATA");
        e->text += s_.substr(pos_ + 9, end - pos_ - 9);
        pos_ = end + 3;
        continue;
      }
      if (Peek('<')) {
        if (pos_ + 1 < s_.size() && (s_[pos_ + 1] == '?' || s_[pos_ + 1] == '!')) {
          return Error("unexpected markup");
        }
        XmlElement child;
        if (!Element(&child, prefixes, depth + 1)) return false;
        e->children.push_back(std::move(child));
        continue;
      }
      if (Starts("]]>")) return Error("']]>' in text");
      if (Peek('&')) {
        ++pos_;
        if (!Reference(&e->text)) return false;
        continue;
      }
      e->text += s_[pos_++];
    }
  }

  std::string_view s_;
  size_t pos_ = 0;
  std::string error_;
};

}  // namespace seamnav::formats::testing
