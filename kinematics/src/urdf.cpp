// URDF serial chains through urdfdom.
#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "urdf_chain.hpp"

#include "capwatch/core/format.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/io/files.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace capwatch::kinematics {

namespace detail {
namespace {

/// Error messages list at most this many link or joint names.
constexpr std::size_t kMaxNamesInMessage = 8;
/// A URDF axis whose length is further than this from 1 is refused rather than normalised: the
/// format requires a unit vector, and a wrong one usually means a typo.
constexpr double kAxisUnitTolerance = 1e-6;

/// Collects urdfdom's error messages while it parses, so that they reach the user in the one
/// InputError line instead of a separate console print. Installed only for the parse call.
class CollectErrors : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      messages.append(messages.empty() ? "" : "; ").append(text);
    }
  }
  std::string messages;
};

/// Installs a handler for one scope, restoring the previous one however the scope is left.
class CollectScope {
 public:
  explicit CollectScope(CollectErrors& e) { console_bridge::useOutputHandler(&e); }
  ~CollectScope() { console_bridge::restorePreviousOutputHandler(); }
  CollectScope(const CollectScope&) = delete;
  CollectScope& operator=(const CollectScope&) = delete;
};

/// What XmlBoundsScanner reports of each element when asked: its name, its attributes (name and
/// raw value between the quotes) and the line of its start tag; and each end tag.
class XmlTagObserver {
 public:
  using Attributes = std::vector<std::pair<std::string_view, std::string_view>>;
  virtual ~XmlTagObserver() = default;
  virtual void start(std::string_view name, const Attributes& attributes, long line,
                     bool closes_itself) = 0;
  virtual void end() = 0;
};

/// Which parser reads the text the scanner bounds: where a construct ends is the parser's choice.
enum class XmlDialect {
  /// TinyXML 1, urdfdom's parser. Its rules, where they differ from the XML specification: "<?xml"
  /// (any case) starts a declaration that ends at its first '>' outside the quoted values of its
  /// version, encoding and standalone attributes; any other "<?", "<!" (but comments and CDATA) and
  /// '<' not followed by a letter or '_' start a node that ends at the first '>'; a character
  /// reference "&#...;" in text or in an attribute value runs to the next ';' when the characters
  /// before it, back to the last 'x' (or '#'), are hexadecimal (or decimal) digits, whatever lies
  /// between, markup and quotes included.
  tinyxml,
  /// A parser that follows the specification (Assimp's, for Collada meshes): a processing
  /// instruction ends at "?>".
  standard,
};

/// The markup scanner behind check_xml_bounds: counts start tags, their attributes and the open
/// element depth in one pass, skipping comments, CDATA, processing instructions, declarations and
/// character references exactly where the dialect's parser ends them (text the scanner skipped but
/// the parser read as markup would be nesting nobody counted), and hands each element to an
/// observer when given one. It does not validate: where the parser would stop with an error, the
/// scan goes on (it counts what the parser never reads), or ends when no reading is possible.
class XmlBoundsScanner {
 public:
  XmlBoundsScanner(std::string_view xml, const std::string& path, const std::string& field,
                   XmlDialect dialect, XmlTagObserver* observer = nullptr)
      : xml_(xml), path_(path), field_(field), tinyxml_(dialect == XmlDialect::tinyxml),
        observer_(observer) {}

  void run() {
    while (i_ < xml_.size()) {
      const std::size_t lt = text_end(i_);
      if (lt == std::string_view::npos) return;
      skip_to(lt);
      const std::string_view rest = xml_.substr(i_);
      if (tinyxml_ && starts_with_ignoring_case(rest, "<?xml")) {
        if (!declaration()) return;
      } else if (rest.starts_with("<!--")) {
        if (!skip_past("-->", 4)) return;
      } else if (rest.starts_with("<![CDATA[")) {
        if (!skip_past("]]>", 9)) return;
      } else if (rest.starts_with("<?") && !tinyxml_) {
        if (!skip_past("?>", 2)) return;
      } else if (rest.starts_with("</")) {
        if (depth_ > 0) --depth_;
        if (observer_ != nullptr) observer_->end();
        if (!skip_past(">", 2)) return;
      } else if (rest.starts_with("<!") ||
                 (tinyxml_ && (rest.size() < 2 || !tinyxml_name_start(rest[1])))) {
        if (tinyxml_ && starts_with_ignoring_case(rest, "<!doctype")) doctype(rest);
        if (!skip_past(">", 1)) return;
      } else if (!start_tag()) {
        return;
      }
    }
  }

 private:
  static bool is_space(char c) { return std::string_view(" \t\n\v\f\r").find(c) != std::string_view::npos; }
  /// TinyXML's first character of an element name: a letter, '_' or any byte from 127 up.
  static bool tinyxml_name_start(char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 127 || (u < 127 && std::isalpha(u) != 0) || c == '_';
  }
  static bool tinyxml_name_char(char c) {
    const auto u = static_cast<unsigned char>(c);
    return tinyxml_name_start(c) || std::isdigit(u) != 0 || c == '-' || c == '.' || c == ':';
  }
  static bool starts_with_ignoring_case(std::string_view text, std::string_view prefix) {
    if (text.size() < prefix.size()) return false;
    for (std::size_t k = 0; k < prefix.size(); ++k) {
      if (std::tolower(static_cast<unsigned char>(text[k])) != prefix[k]) return false;
    }
    return true;
  }
  /// The next '<' the parser reads as markup, from `from` in text; npos when there is none.
  std::size_t text_end(std::size_t from) const {
    if (!tinyxml_) return xml_.find('<', from);
    for (std::size_t j = from;;) {
      j = xml_.find_first_of("<&", j);
      if (j == std::string_view::npos || xml_[j] == '<') return j;
      j = reference_end(j);
    }
  }
  /// Where TinyXML goes on after the '&' at `at` in text or in a quoted attribute value: past a
  /// numeric reference as it delimits one (class comment), else past the '&' (a named reference
  /// holds no markup; where the reference is malformed the parser stops with an error).
  std::size_t reference_end(std::size_t at) const {
    if (!tinyxml_ || at + 2 >= xml_.size() || xml_[at + 1] != '#') return at + 1;
    const bool hex = xml_[at + 2] == 'x';
    const std::size_t semi = xml_.find(';', at + (hex ? 3 : 2));
    if (semi == std::string_view::npos) return at + 1;
    for (std::size_t q = semi - 1; xml_[q] != (hex ? 'x' : '#'); --q) {
      const auto u = static_cast<unsigned char>(xml_[q]);
      if ((hex ? std::isxdigit(u) : std::isdigit(u)) == 0) return at + 1;
    }
    return semi + 1;
  }
  /// TinyXML's white space from `at` (isspace); a UTF-8 byte order mark, U+FFFE or U+FFFF, which it
  /// skips as white space in a UTF-8 document only, is refused: where it stands inside a
  /// declaration, the declaration's end depends on the encoding TinyXML has guessed.
  std::size_t declaration_space(std::size_t at) const {
    while (at < xml_.size()) {
      const std::string_view rest = xml_.substr(at);
      if (rest.starts_with("\xEF\xBB\xBF") || rest.starts_with("\xEF\xBF\xBE") ||
          rest.starts_with("\xEF\xBF\xBF")) {
        fail_at(at, "a byte order mark (or U+FFFE, U+FFFF) inside an XML declaration");
      }
      if (!is_space(xml_[at])) break;
      ++at;
    }
    return at;
  }
  /// One attribute of a TinyXML declaration from its name at `at`: the position after its value.
  std::size_t declaration_attribute(std::size_t at) const {
    const auto unreadable = [&] {
      fail_at(at, "an XML declaration the XML parser cannot read (give <?xml version=\"1.0\"?>)");
    };
    std::size_t p = at;
    while (p < xml_.size() && tinyxml_name_char(xml_[p])) ++p;
    p = declaration_space(p);
    if (p >= xml_.size() || xml_[p] != '=') unreadable();
    p = declaration_space(p + 1);
    if (p >= xml_.size()) unreadable();
    const char quote = xml_[p];
    if (quote == '"' || quote == '\'') {
      for (++p; p < xml_.size() && xml_[p] != quote;) p = xml_[p] == '&' ? reference_end(p) : p + 1;
      if (p >= xml_.size()) unreadable();
      return p + 1;
    }
    for (; p < xml_.size() && !is_space(xml_[p]) && xml_[p] != '/' && xml_[p] != '>'; ++p) {
      if (xml_[p] == '"' || xml_[p] == '\'') unreadable();
    }
    return p;
  }
  /// A TinyXML declaration from its '<' (XmlDialect::tinyxml), read as TinyXML reads it.
  bool declaration() {
    std::size_t p = i_ + 5;
    while (p < xml_.size()) {
      if (xml_[p] == '>') {
        skip_to(p + 1);
        return true;
      }
      p = declaration_space(p);
      const std::string_view rest = xml_.substr(p);
      if (starts_with_ignoring_case(rest, "version") || starts_with_ignoring_case(rest, "encoding") ||
          starts_with_ignoring_case(rest, "standalone")) {
        p = declaration_attribute(p);
      } else {
        while (p < xml_.size() && xml_[p] != '>' && !is_space(xml_[p])) ++p;
      }
    }
    return false;
  }
  /// A DOCTYPE at the start of `rest`. TinyXML ends it at its first '>', where the XML
  /// specification ends it at the first '>' outside quoted literals and the internal subset
  /// ('[...]'); where the two differ (a '>' in a literal, or in a declaration of the subset),
  /// TinyXML reads the rest as text before the root and fails with "Could not find the 'robot'
  /// element", at no line: refused here at the DOCTYPE's line. The scan stops at TinyXML's end (a
  /// DOCTYPE both read alike) or fails, so each DOCTYPE is read once.
  void doctype(std::string_view rest) const {
    char quote = 0;
    bool subset = false;
    for (std::size_t k = 9; k < rest.size(); ++k) {
      const char c = rest[k];
      if (quote != 0) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '[') {
        subset = true;
      } else if (c == ']') {
        subset = false;
      } else if (c == '>' && !subset) {
        return;  // the specification's end
      }
      if (c == '>') {  // TinyXML's end, inside a literal or the subset
        fail_at(i_, "a DOCTYPE whose '>' inside a quoted value or an internal subset ('[...]') the "
                    "XML parser takes for its end (remove the DOCTYPE: a URDF needs none)");
      }
    }
    // No '>' at all: the parser fails on the file with its own error.
  }
  [[noreturn]] void fail_at(std::size_t at, const std::string& message) const {
    throw InputError(path_, line_ + static_cast<long>(std::count(
                                        xml_.begin() + static_cast<std::ptrdiff_t>(i_),
                                        xml_.begin() + static_cast<std::ptrdiff_t>(at), '\n')),
                     field_, message);
  }
  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(path_, line_, field_, message);
  }
  /// Moves to position `to`, counting the line breaks passed.
  void skip_to(std::size_t to) {
    line_ += std::count(xml_.begin() + static_cast<std::ptrdiff_t>(i_),
                        xml_.begin() + static_cast<std::ptrdiff_t>(to), '\n');
    i_ = to;
  }
  /// Moves past the first `end` that starts `from` characters or more after the current '<'.
  bool skip_past(std::string_view end, std::size_t from) {
    const std::size_t at = xml_.find(end, i_ + from);
    if (at == std::string_view::npos) return false;
    skip_to(at + end.size());
    return true;
  }
  /// One start tag from its '<': counts it, its attributes ('=' outside quotes) and, unless it
  /// closes itself, one more level of depth.
  bool start_tag() {
    if (++elements_ > kMaxXmlElements) {
      fail("more than " + std::to_string(kMaxXmlElements) + " elements");
    }
    std::size_t attributes = 0;
    char quote = 0;
    std::size_t name_end = i_ + 1;
    while (name_end < xml_.size() && std::string_view(" \t\r\n/>").find(xml_[name_end]) ==
                                         std::string_view::npos) {
      ++name_end;
    }
    attributes_.clear();
    std::size_t token = name_end, value_start = 0;  // the start of the attribute name being read
    bool value_next = false;  // after an '=': the value, which must be quoted
    for (std::size_t j = i_ + 1; j < xml_.size(); ++j) {
      const char c = xml_[j];
      if (value_next && quote == 0 && c != '"' && c != '\'' &&
          std::string_view(" \t\r\n").find(c) == std::string_view::npos) {
        // XML quotes every value; TinyXML reads an unquoted one its own way (to the next blank,
        // '/' or '>'), which a scan that reads it otherwise would not see as urdfdom does.
        fail_at(j, "an attribute value without quotes");
      }
      if (quote != 0) {
        if (c == '&') {
          j = reference_end(j) - 1;  // TinyXML reads a reference whole, a quote in it included
        } else if (c == quote) {
          quote = 0;
          if (observer_ != nullptr && !attributes_.empty()) {
            attributes_.back().second = xml_.substr(value_start, j - value_start);
          }
          token = j + 1;
        }
      } else if (c == '"' || c == '\'') {
        quote = c;
        value_start = j + 1;
        value_next = false;
      } else if (c == '=') {
        value_next = true;
        if (++attributes > kMaxXmlAttributes) {
          fail("an element with more than " + std::to_string(kMaxXmlAttributes) + " attributes");
        }
        if (observer_ != nullptr) {
          std::string_view key = xml_.substr(token, j - token);
          const std::size_t a = key.find_first_not_of(" \t\r\n");
          const std::size_t b = key.find_last_not_of(" \t\r\n");
          key = a == std::string_view::npos ? std::string_view() : key.substr(a, b - a + 1);
          for (const auto& [seen, value] : attributes_) {
            // TinyXML refuses it with "Error parsing Element." and no line.
            if (seen == key) fail_at(j, "attribute " + quoted_excerpt(key) + " given twice");
          }
          attributes_.emplace_back(key, std::string_view());
        }
      } else if (c == '>') {
        const bool closes_itself = xml_[j - 1] == '/';
        if (observer_ != nullptr) {
          observer_->start(xml_.substr(i_ + 1, name_end - i_ - 1), attributes_, line_,
                           closes_itself);
        }
        skip_to(j + 1);
        if (!closes_itself && ++depth_ > kMaxXmlDepth) {
          fail("elements nested deeper than " + std::to_string(kMaxXmlDepth) + " levels");
        }
        return true;
      }
    }
    return false;
  }

  std::string_view xml_;
  const std::string& path_;
  const std::string& field_;
  bool tinyxml_;
  XmlTagObserver* observer_ = nullptr;
  XmlTagObserver::Attributes attributes_;
  std::size_t i_ = 0;
  long line_ = 1;
  std::size_t depth_ = 0;
  std::size_t elements_ = 0;
};

/// The code point of the reference "&ref;": one of XML's five named entities, or a numeric
/// reference (&#N; or &#xH;) to a Unicode scalar value other than NUL; nullopt for anything else.
std::optional<std::uint32_t> reference_code_point(std::string_view ref) {
  static constexpr std::array<std::pair<std::string_view, char>, 5> kNamed{
      {{"amp", '&'}, {"lt", '<'}, {"gt", '>'}, {"quot", '"'}, {"apos", '\''}}};
  for (const auto& [n, c] : kNamed) {
    if (ref == n) return static_cast<std::uint32_t>(c);
  }
  if (ref.size() < 2 || ref[0] != '#') return std::nullopt;
  const bool hex = ref[1] == 'x';
  const std::string_view digits = ref.substr(hex ? 2 : 1);
  unsigned long cp = 0;
  const auto [end, ec] =
      std::from_chars(digits.data(), digits.data() + digits.size(), cp, hex ? 16 : 10);
  if (digits.empty() || ec != std::errc{} || end != digits.data() + digits.size() || cp == 0 ||
      cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
    return std::nullopt;
  }
  return static_cast<std::uint32_t>(cp);
}

/// True when raw holds a reference that TinyXML may read otherwise than decode_xml_references: an
/// unknown entity or a bare '&' (TinyXML drops the '&'), or a numeric character reference beyond
/// ASCII, which TinyXML decodes by the encoding it takes the file to be in (without a declaration,
/// &#xC3;&#xA9; is the two bytes of "é"). A name holding one is refused rather than read otherwise
/// than urdfdom reads it.
bool has_unsure_reference(std::string_view raw) {
  for (std::size_t at = raw.find('&'); at != std::string_view::npos; at = raw.find('&', at + 1)) {
    const std::size_t semi = raw.find(';', at);
    if (semi == std::string_view::npos) return true;
    const std::optional<std::uint32_t> cp = reference_code_point(raw.substr(at + 1, semi - at - 1));
    if (!cp || *cp >= 0x80) return true;
  }
  return false;
}

/// An attribute's raw text with XML's character references decoded (reference_code_point, as
/// UTF-8); an unknown or malformed reference is kept as written. For a name, that is TinyXML's
/// reading wherever has_unsure_reference is false.
std::string decode_xml_references(std::string_view raw) {
  std::string out;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const std::size_t semi = raw[i] == '&' ? raw.find(';', i) : std::string_view::npos;
    const std::optional<std::uint32_t> cp =
        semi == std::string_view::npos || semi - i > 10
            ? std::nullopt
            : reference_code_point(raw.substr(i + 1, semi - i - 1));
    if (cp) {
      append_utf8(out, *cp);
      i = semi;
    } else {
      out += raw[i];
    }
  }
  return out;
}

/// What urdfdom reads without a word and a URDF's author did not mean, seen in the text: a second
/// top-level element (urdfdom reads the first), a child element given twice in a joint (it reads
/// one of them), and which of lower and upper a joint's <limit> gives (it reads a missing one as
/// 0). One pass, together with the bounds (XmlBoundsScanner).
class UrdfTextFacts : public XmlTagObserver {
 public:
  struct JointFacts {
    long line = 0;        ///< the line of the joint's (first) start tag
    long limit_line = 0;  ///< 0: no <limit>
    std::string parent, child;  ///< the links of its <parent> and <child>, decoded
    bool has_lower = false, has_upper = false;
    std::string repeated;  ///< the first child element given twice, "" when none
    long repeated_line = 0;
  };
  std::map<std::string, JointFacts, std::less<>> joints;
  std::map<std::string, long, std::less<>> link_lines;  ///< each link's (first) start tag
  long second_root_line = 0;  ///< the line of a top-level element after the first, 0 when none
  /// The first joint or link name given twice (urdfdom refuses it without a line), and a joint
  /// type urdfdom does not know (the same).
  struct Repeat {
    long line = 0;  ///< 0: none
    long first_line = 0;
    std::string kind, name;
  } repeated_name;
  struct BadType {
    long line = 0;  ///< 0: none
    std::string joint, type;
  } bad_type;
  /// The first name (of a joint, a link, a joint's parent or child) holding a reference TinyXML
  /// may read otherwise (has_unsure_reference).
  struct BadReference {
    long line = 0;  ///< 0: none
    std::string value;
  } bad_reference;

  /// Every element the scan opened was closed, under one root: the facts are the whole file's
  /// (a truncated text's are not, and its graph is not judged from them).
  bool complete() const { return stack_.empty() && roots_ >= 1; }

  /// The line of joint `name`'s start tag, of link `name`'s; 0 when the text has none.
  long joint_line(std::string_view name) const {
    const auto it = joints.find(name);
    return it == joints.end() ? 0 : it->second.line;
  }
  long link_line(std::string_view name) const {
    const auto it = link_lines.find(name);
    return it == link_lines.end() ? 0 : it->second;
  }
  /// The first number of a joint's <limit> that is not a finite number, with its line: urdfdom
  /// refuses it without one ("velocity value (nan) is not a valid float").
  struct BadNumber {
    long line = 0;  ///< 0: none
    std::string joint, attribute, value;
  } bad_limit;

  void start(std::string_view name, const Attributes& attributes, long line,
             bool closes_itself) override {
    if (stack_.empty()) {
      if (++roots_ > 1 && second_root_line == 0) second_root_line = line;
    } else if (stack_.size() == 1 && name == "joint") {
      current_ = nullptr;
      seen_ = 0;
      std::string type;
      for (const auto& [key, value] : attributes) {
        // Keyed as urdfdom names the joint: with its character references decoded.
        if (key == "name") {
          current_name_ = name_text(value, line);
          const auto [it, first] = joints.try_emplace(current_name_);
          current_ = &it->second;
          if (first) {
            current_->line = line;
          } else {
            note_repeat("joint", current_name_, current_->line, line);
          }
        }
        if (key == "type") type = decode_xml_references(value);
      }
      if (current_ != nullptr && bad_type.line == 0 &&
          std::find(kJointTypes.begin(), kJointTypes.end(), type) == kJointTypes.end()) {
        bad_type = {line, current_name_, type};
      }
    } else if (stack_.size() == 1 && name == "link") {
      for (const auto& [key, value] : attributes) {
        if (key != "name") continue;
        const std::string link = name_text(value, line);
        const auto [it, first] = link_lines.emplace(link, line);
        if (!first) note_repeat("link", link, it->second, line);
      }
    } else if (stack_.size() == 2 && stack_.back() == "joint" && current_ != nullptr) {
      // The children urdfdom reads one of (others are not read at all): a bit each, so that a
      // joint with 190,000 children costs no more than one with six.
      const auto known = std::find(kJointChildren.begin(), kJointChildren.end(), name);
      if (known != kJointChildren.end()) {
        const auto bit = std::uint32_t{1} << (known - kJointChildren.begin());
        if ((seen_ & bit) != 0 && current_->repeated.empty()) {
          current_->repeated = std::string(name);
          current_->repeated_line = line;
        }
        seen_ |= bit;
      }
      if (name == "parent" || name == "child") {  // the first (a second is refused as repeated)
        std::string& link = name == "parent" ? current_->parent : current_->child;
        for (const auto& [key, value] : attributes) {
          if (key == "link" && link.empty()) link = name_text(value, line);
        }
      }
      if (name == "limit") {
        current_->limit_line = line;
        for (const auto& [key, value] : attributes) {
          current_->has_lower |= key == "lower";
          current_->has_upper |= key == "upper";
          const bool numeric =
              key == "lower" || key == "upper" || key == "effort" || key == "velocity";
          if (numeric && bad_limit.line == 0 && !finite_number(decode_xml_references(value))) {
            bad_limit = {line, current_name_, std::string(key), std::string(value)};
          }
        }
      }
    }
    if (!closes_itself) stack_.emplace_back(name);
  }
  void end() override {
    if (stack_.empty()) return;
    if (stack_.size() == 2 && stack_.back() == "joint") current_ = nullptr;
    stack_.pop_back();
  }

 private:
  // A name as urdfdom reads it; one it may read otherwise (has_unsure_reference) is noted.
  std::string name_text(std::string_view raw, long line) {
    if (bad_reference.line == 0 && has_unsure_reference(raw)) {
      bad_reference = {line, std::string(raw)};
    }
    return decode_xml_references(raw);
  }
  void note_repeat(const char* kind, const std::string& name, long first_line, long line) {
    if (repeated_name.line == 0) repeated_name = {line, first_line, kind, name};
  }
  // The joint types urdfdom reads (a missing type is one it does not).
  static constexpr std::array<std::string_view, 6> kJointTypes{
      "revolute", "continuous", "prismatic", "fixed", "floating", "planar"};
  static constexpr std::array<std::string_view, 9> kJointChildren{
      "origin", "parent", "child", "axis", "limit", "mimic", "calibration", "dynamics",
      "safety_controller"};
  // A number as a URDF writes one: optional blanks around the one number syntax, finite.
  static bool finite_number(std::string_view text) {
    double v = 0.0;
    return *number_problem(trim(text), v) == '\0' && std::isfinite(v);
  }

  std::vector<std::string> stack_;
  std::string current_name_;
  std::uint32_t seen_ = 0;
  JointFacts* current_ = nullptr;
  std::size_t roots_ = 0;
};

/// Up to kMaxNamesInMessage names, quoted, then ", ..." when there are more.
std::string names_of(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t k = 0; k < names.size() && k < kMaxNamesInMessage; ++k) {
    out.append(out.empty() ? "" : ", ").append(quoted_excerpt(names[k]));
  }
  if (names.size() > kMaxNamesInMessage) out.append(", ...");
  return out;
}

urdf::LinkConstSharedPtr find_link(const urdf::ModelInterface& model, const std::string& path,
                                   const std::string& name, const char* field) {
  urdf::LinkConstSharedPtr link = model.getLink(name);
  if (!link) {
    std::vector<std::string> names;
    for (const auto& [n, l] : model.links_) names.push_back(n);
    throw InputError(path, 0, field,
                     "no link named " + quoted_excerpt(name) + " (links: " + names_of(names) + ")");
  }
  return link;
}

/// A joint or link name given twice is refused at its second start tag. urdfdom refuses it too,
/// without a line; where it did not (it read the text otherwise than the facts), the graph the
/// facts describe would not be the model's.
void check_names_given_once(const UrdfTextFacts& facts, const std::string& path) {
  const auto& r = facts.repeated_name;
  if (r.line == 0) return;
  throw InputError(path, r.line, r.kind + " " + quoted_excerpt(r.name),
                   "given twice (first at line " + std::to_string(r.first_line) + ")");
}

/// The joint graph is judged from the text's facts (check_joint_graph), so they must name the links
/// and joints urdfdom built, each joint between the same links; where they differ the text holds a
/// construct this scan reads otherwise than TinyXML, and the file is refused rather than trusted.
void check_facts_are_the_model(const UrdfTextFacts& facts, const urdf::ModelInterface& model,
                               const std::string& path) {
  bool same = facts.link_lines.size() == model.links_.size() &&
              facts.joints.size() == model.joints_.size();
  for (const auto& [name, link] : model.links_) same = same && facts.link_lines.count(name) != 0;
  for (const auto& [name, joint] : model.joints_) {
    const auto f = facts.joints.find(name);
    same = same && f != facts.joints.end() && f->second.parent == joint->parent_link_name &&
           f->second.child == joint->child_link_name;
  }
  if (!same) {
    throw InputError(path, 0, "urdf",
                     "urdfdom read other links or joints than the text names (a construct that "
                     "TinyXML reads its own way): write plain, quoted names");
  }
}

/// The joint graph is a tree: every joint joins two different existing links, no link has two
/// parent joints, there is one root and every link is reached from it (no loop). urdfdom checks
/// only part of this, and its tree walks do not terminate on a loop. Judged from the text's facts
/// (the joints' <parent> and <child>, as urdfdom reads them), so that each error is named at the
/// line of the joint or link it is about, also where urdfdom refuses the file with a message of
/// its own and no line.
void check_joint_graph(const UrdfTextFacts& facts, const std::string& path) {
  const auto& links = facts.link_lines;
  const auto& joints = facts.joints;
  if (links.size() > kMaxUrdfLinks || joints.size() > kMaxUrdfLinks) {
    throw InputError(path, 0, "urdf",
                     std::to_string(links.size()) + " links and " + std::to_string(joints.size()) +
                         " joints (at most " + std::to_string(kMaxUrdfLinks) + " each)");
  }
  std::map<std::string, std::string> parent_joint;  // child link -> its joint
  std::map<std::string, std::vector<std::string>> child_links;  // parent link -> its children
  for (const auto& [name, joint] : joints) {
    const std::string field = "joint " + quoted_excerpt(name);
    for (const std::string* link : {&joint.parent, &joint.child}) {
      if (links.count(*link) == 0) {
        throw InputError(path, joint.line, field + (link == &joint.parent ? " parent" : " child"),
                         "no link named " + quoted_excerpt(*link));
      }
    }
    if (joint.parent == joint.child) {
      throw InputError(path, joint.line, field,
                       "parent and child are the same link " + quoted_excerpt(joint.child));
    }
    const auto [it, inserted] = parent_joint.emplace(joint.child, name);
    if (!inserted) {
      // Named at the later of the two joints, the one that made the second parent.
      const long line = std::max(joint.line, facts.joint_line(it->second));
      throw InputError(path, line, "link " + quoted_excerpt(joint.child),
                       "is the child of two joints, " + names_of({it->second, name}) +
                           " (a URDF is a tree: one parent joint per link)");
    }
    child_links[joint.parent].push_back(joint.child);
  }
  std::vector<std::string> roots;
  for (const auto& [name, line] : links) {
    if (parent_joint.count(name) == 0) roots.push_back(name);
  }
  if (roots.size() > 1) {
    // Named at the second root link in the text.
    std::vector<long> lines;
    for (const std::string& r : roots) lines.push_back(facts.link_line(r));
    std::sort(lines.begin(), lines.end());
    throw InputError(path, lines[1], "urdf",
                     "more than one root link (links without a parent joint: " + names_of(roots) +
                         ")");
  }
  // Every link has at most one parent, so the links the root does not reach hang below a loop.
  std::set<std::string> reached;
  if (!roots.empty()) {
    std::vector<std::string> todo{roots.front()};
    reached.insert(roots.front());
    while (!todo.empty()) {
      const std::string link = std::move(todo.back());
      todo.pop_back();
      const auto c = child_links.find(link);
      if (c == child_links.end()) continue;
      for (const std::string& child : c->second) {
        if (reached.insert(child).second) todo.push_back(child);
      }
    }
  }
  if (reached.size() == links.size()) return;
  std::string on_loop;
  for (const auto& [name, line] : links) {
    if (reached.count(name) == 0) {
      on_loop = name;
      break;
    }
  }
  // Going up links.size() parents from an unreached link certainly ends on the loop.
  for (std::size_t k = 0; k < links.size(); ++k) {
    on_loop = joints.find(parent_joint.at(on_loop))->second.parent;
  }
  std::vector<std::string> loop_joints;
  std::string link = on_loop;
  do {
    const std::string& j = parent_joint.at(link);
    loop_joints.push_back(j);
    link = joints.find(j)->second.parent;
  } while (link != on_loop);
  throw InputError(path, facts.link_line(on_loop), "link " + quoted_excerpt(on_loop),
                   "the joints " + names_of(loop_joints) +
                       " form a loop through it (a URDF is a tree; capwatch takes serial chains)");
}

/// The single leaf below `base`, or an InputError naming the first link where the tree branches.
/// The tree is checked (check_joint_graph), so the walk ends within links.size() steps.
urdf::LinkConstSharedPtr single_leaf(const urdf::LinkConstSharedPtr& base, const std::string& path,
                                     const UrdfTextFacts& facts) {
  urdf::LinkConstSharedPtr link = base;
  while (!link->child_links.empty()) {
    if (link->child_links.size() > 1) {
      std::vector<std::string> names;
      for (const auto& c : link->child_links) names.push_back(c->name);
      throw InputError(path, facts.link_line(link->name), "tip link",
                       "the tree branches at link " + quoted_excerpt(link->name) +
                           " (children: " + names_of(names) +
                           "): name the tip link of the serial chain");
    }
    link = link->child_links.front();
  }
  return link;
}

/// The URDF text, refused before reading when the file is larger than kMaxUrdfBytes.
std::string read_urdf_text(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxUrdfBytes) {
    throw InputError(path, 0, "urdf",
                     "file of " + std::to_string(size) + " bytes (at most " +
                         std::to_string(kMaxUrdfBytes) + ")");
  }
  std::string xml = read_text_file(path);
  if (xml.size() > kMaxUrdfBytes) {
    throw InputError(path, 0, "urdf", "more than " + std::to_string(kMaxUrdfBytes) + " bytes");
  }
  return xml;
}

void check_finite_pose(const Eigen::Isometry3d& X, const std::string& path, long line,
                       const std::string& field) {
  if (!X.matrix().allFinite()) throw InputError(path, line, field, "not finite");
}

}  // namespace

std::size_t first_content(std::string_view text) {
  const std::string_view bom = "\xEF\xBB\xBF";
  return text.find_first_not_of(" \t\r\n", text.starts_with(bom) ? bom.size() : 0);
}

bool is_xml_text(std::string_view text) {
  const std::size_t at = first_content(text);
  return at != std::string_view::npos && text[at] == '<';
}

void check_xml_bounds(std::string_view xml, const std::string& path, const std::string& field) {
  XmlBoundsScanner(xml, path, field, XmlDialect::standard).run();
}

UrdfChain read_urdf_chain(const std::string& path, const std::string& base_link,
                          const std::string& tip_link) {
  const std::string xml = read_urdf_text(path);
  // TinyXML calls a text without an element "empty": a DH model given as a URDF, say.
  if (!is_xml_text(xml)) {
    throw InputError(path, 0, "urdf",
                     first_content(xml) == std::string::npos
                         ? "the file is empty"
                         : "not XML (a URDF starts with '<'; a DH model is an INI file, read by "
                           "--robot)");
  }
  // TinyXML, urdfdom's parser, takes a lead byte's length on trust and steps over the end of the
  // text when the character is cut off: the text is checked before it.
  check_utf8(xml, path, "urdf");
  UrdfTextFacts facts;
  // The bounds of check_xml_bounds as TinyXML delimits the text, and the facts.
  XmlBoundsScanner(xml, path, "urdf", XmlDialect::tinyxml, &facts).run();
  if (facts.bad_reference.line != 0) {
    throw InputError(path, facts.bad_reference.line, "urdf",
                     "the name " + quoted_excerpt(facts.bad_reference.value) +
                         " holds a reference TinyXML reads its own way (an unknown entity, a bare "
                         "'&', or a character beyond ASCII, which it decodes by the encoding it "
                         "takes the file to be in): write the character itself");
  }
  UrdfChain out;
  {
    CollectErrors errors;
    const CollectScope scope(errors);
    out.model = urdf::parseURDF(xml);
    // urdfdom reports some errors (a malformed <collision>, say) and goes on without the element:
    // any error it reports refuses the file.
    if (!out.model || !errors.messages.empty()) {
      // urdfdom's message has no line: a name given twice, a joint type it does not know and a
      // limit value the scan saw are named at their own.
      check_names_given_once(facts, path);
      if (facts.bad_type.line != 0) {
        throw InputError(path, facts.bad_type.line,
                         "joint " + quoted_excerpt(facts.bad_type.joint) + " type",
                         quoted_excerpt(facts.bad_type.type) +
                             " is not a joint type (revolute, continuous, prismatic, fixed, "
                             "floating, planar)");
      }
      // urdfdom's graph complaints ("Failed to build tree", "Two root links") without a line:
      // the same judged from the text, when the text is whole.
      if (facts.complete()) check_joint_graph(facts, path);
      if (facts.bad_limit.line != 0) {
        throw InputError(path, facts.bad_limit.line,
                         "joint " + quoted_excerpt(facts.bad_limit.joint) + " <limit> " +
                             facts.bad_limit.attribute,
                         quoted_excerpt(facts.bad_limit.value) + " is not a finite number");
      }
      throw InputError(path, 0, "urdf",
                       errors.messages.empty() ? "not a valid URDF" : errors.messages);
    }
  }
  const urdf::ModelInterface& model = *out.model;
  try {
    if (facts.second_root_line != 0) {
      throw InputError(path, facts.second_root_line, "urdf",
                       "a second top-level element (urdfdom would read the first and ignore this "
                       "one)");
    }
    for (const auto& [name, f] : facts.joints) {
      if (!f.repeated.empty()) {
        throw InputError(path, f.repeated_line, "joint " + quoted_excerpt(name),
                         "<" + f.repeated + "> given twice (urdfdom would read one and ignore the "
                         "other)");
      }
    }
    check_names_given_once(facts, path);
    check_facts_are_the_model(facts, model, path);
    check_joint_graph(facts, path);
  } catch (const InputError&) {
    // urdfdom links a loop's links to each other through owning pointers (child_links), so the
    // model of a refused file would never be freed: cut those links before it goes (whatever
    // refused it: a file with a second root or a repeated child can hold a loop too).
    for (const auto& [name, link] : out.model->links_) {
      link->child_links.clear();
      link->child_joints.clear();
    }
    throw;
  }
  const urdf::LinkConstSharedPtr base =
      base_link.empty() ? model.getRoot() : find_link(model, path, base_link, "base link");
  const urdf::LinkConstSharedPtr tip =
      tip_link.empty() ? single_leaf(base, path, facts)
                       : find_link(model, path, tip_link, "tip link");
  out.base_link = base->name;
  out.tip_link = tip->name;

  // Walk up from the tip; the tree (check_joint_graph) has one path, which must pass through the
  // base, and ends at the root within links.size() steps.
  std::vector<urdf::JointConstSharedPtr> path_joints;
  for (urdf::LinkConstSharedPtr l = tip; l != base; l = l->getParent()) {
    // The graph is a tree (checked), so this ends within links.size() steps; the bound makes
    // sure of it whatever the model holds.
    if (!l->parent_joint || path_joints.size() > model.links_.size()) {
      throw InputError(path, 0, "tip link",
                       "link " + quoted_excerpt(tip->name) + " is not below base link " +
                           quoted_excerpt(base->name));
    }
    path_joints.push_back(l->parent_joint);
  }
  std::reverse(path_joints.begin(), path_joints.end());

  out.bodies.push_back({{base, Eigen::Isometry3d::Identity()}});
  Eigen::Isometry3d X_PL = Eigen::Isometry3d::Identity();  // current link in the current body frame
  for (const urdf::JointConstSharedPtr& uj : path_joints) {
    const std::string field = "joint " + quoted_excerpt(uj->name);
    const long joint_line = facts.joint_line(uj->name);  // where its errors are named
    const auto joint_facts = facts.joints.find(uj->name);
    const long limit_line =  // the <limit>'s, for its values; the joint's without one
        joint_facts != facts.joints.end() && joint_facts->second.limit_line != 0
            ? joint_facts->second.limit_line
            : joint_line;
    const Eigen::Isometry3d X_PJ = X_PL * to_isometry(uj->parent_to_joint_origin_transform);
    check_finite_pose(X_PJ, path, joint_line, field + " origin");
    const urdf::LinkConstSharedPtr child = model.getLink(uj->child_link_name);
    if (uj->type == urdf::Joint::FIXED) {
      X_PL = X_PJ;
      out.bodies.back().push_back({child, X_PL});
      continue;
    }
    Joint j;
    j.name = uj->name;
    j.X_PJ = X_PJ;
    j.axis_J = Eigen::Vector3d(uj->axis.x, uj->axis.y, uj->axis.z);
    switch (uj->type) {
      case urdf::Joint::REVOLUTE: j.type = JointType::revolute; break;
      case urdf::Joint::CONTINUOUS: j.type = JointType::continuous; break;
      case urdf::Joint::PRISMATIC: j.type = JointType::prismatic; break;
      default:
        throw InputError(path, joint_line, field,
                         "unsupported joint type (a serial chain takes revolute, continuous, "
                         "prismatic and fixed joints)");
    }
    if (uj->mimic) {
      // A mimic joint's angle is another joint's, scaled and offset; the chain reads every movable
      // joint as a configuration value of its own, so a trajectory could set it to an angle the
      // robot never takes, and the watchdog would judge a pose that does not exist.
      throw InputError(path, joint_line, field + " mimic",
                       "follows joint " + quoted_excerpt(uj->mimic->joint_name) +
                           "; mimic joints are not supported in the chain from the base to the "
                           "tip (make the joint fixed, or model the coupling outside the chain)");
    }
    const double axis_norm = j.axis_J.norm();
    if (!(std::abs(axis_norm - 1.0) <= kAxisUnitTolerance)) {
      throw InputError(path, joint_line, field + " axis",
                       "(" + format_double(j.axis_J.x()) + " " + format_double(j.axis_J.y()) + " " +
                           format_double(j.axis_J.z()) + ") is not a unit vector");
    }
    if (uj->limits && j.type != JointType::continuous && joint_facts != facts.joints.end() &&
        !(joint_facts->second.has_lower && joint_facts->second.has_upper)) {
      throw InputError(path, limit_line, field + " limit",
                       std::string("no '") + (joint_facts->second.has_lower ? "upper" : "lower") +
                           "' attribute (urdfdom would read it as 0): give both lower and upper");
    }
    if (uj->limits) {
      j.lower = uj->limits->lower;
      j.upper = uj->limits->upper;
      check_joint_limits_in_range(j, {path, limit_line, field + " limit lower"},
                                  {path, limit_line, field + " limit upper"});
      const double velocity = uj->limits->velocity;
      if (!(velocity >= 0.0) || !std::isfinite(velocity)) {
        throw InputError(path, limit_line, field + " limit velocity",
                         format_double(velocity) + " is not a positive finite velocity");
      }
      // urdfdom stores 0 for a missing velocity attribute; 0 would freeze the joint, so it means
      // "no velocity limit in the model".
      if (velocity > 0.0) j.velocity = velocity;
    } else if (j.type != JointType::continuous) {
      throw InputError(path, joint_line, field + " limit",
                       "a revolute or prismatic joint needs <limit>");
    }
    if (j.type != JointType::continuous && !(j.lower < j.upper)) {
      throw InputError(path, limit_line, field + " limit",
                       "lower " + format_double(j.lower) + " is not below upper " +
                           format_double(j.upper) +
                           " (lower and upper default to 0 when the attributes are missing)");
    }
    out.joints.push_back(std::move(j));
    out.bodies.push_back({{child, Eigen::Isometry3d::Identity()}});
    X_PL = Eigen::Isometry3d::Identity();
  }
  if (out.joints.empty()) {
    throw InputError(path, 0, "tip link",
                     "no movable joint between '" + base->name + "' and '" + tip->name + "'");
  }
  out.X_JF = X_PL;
  return out;
}

}  // namespace detail

SerialChain load_urdf_chain(const std::string& path, const std::string& base_link,
                            const std::string& tip_link) {
  detail::UrdfChain c = detail::read_urdf_chain(path, base_link, tip_link);
  return SerialChain(path, std::move(c.joints), c.X_JF);
}

namespace {

/// The text of a model file up to its first content (a BOM and blanks skipped), or all of it when
/// it has none: what tells a URDF from a DH file.
std::string head_to_content(const std::string& path) {
  std::ifstream in = open_input_file(path);
  std::string head;
  char buffer[4096];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    head.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (detail::first_content(head) != std::string::npos) break;
  }
  return head;
}

}  // namespace

bool is_urdf_file(const std::string& path) { return detail::is_xml_text(head_to_content(path)); }

SerialChain load_chain(const std::string& path, const std::string& base_link,
                       const std::string& tip_link) {
  const std::string head = head_to_content(path);
  if (detail::is_xml_text(head)) return load_urdf_chain(path, base_link, tip_link);
  // A file without content has no format to tell: named .urdf (in any case), it is an empty URDF,
  // not a DH file without its [robot] section.
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (detail::first_content(head) == std::string::npos && extension == ".urdf") {
    throw InputError(path, 0, "urdf", "the file is empty");
  }
  if (!base_link.empty() || !tip_link.empty()) {
    throw InputError(path, 0, base_link.empty() ? "tip link" : "base link",
                     "base and tip links apply to URDF models only; this is a DH file");
  }
  return load_dh_chain(path);
}

namespace detail {

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return X;
}

}  // namespace detail

}  // namespace capwatch::kinematics
