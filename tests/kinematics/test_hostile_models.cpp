// Hostile robot models, cells and meshes through the real commands: each is refused with exit 2 and
// one line naming the file and the element or field, after bounded work (loops in the joint graph,
// deep nesting and huge counts used to hang, overflow the stack or exhaust the memory).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "capwatch/kinematics/radius_fit.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "kinematics_test_support.hpp"

namespace capwatch::kinematics {
namespace {

using capwatch::testing::cli_run;
using capwatch::testing::CliRun;
using testing::kCapsules;
using testing::kThirdParty;
using testing::kUrdf;
using testing::TempDir;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

/// Exit 2, one stderr line, containing every part.
void expect_bad_input(const std::vector<std::string>& args, const std::vector<std::string>& parts) {
  const CliRun r = cli_run(args);
  EXPECT_EQ(r.rc, cli::kExitBadInput) << r.out << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const std::string& p : parts) {
    EXPECT_TRUE(contains(r.err, p)) << "missing '" << p << "' in: " << r.err;
  }
}

std::string joint(
    const std::string& name, const std::string& parent, const std::string& child,
    const std::string& extra = "<axis xyz=\"0 0 1\"/>",
    const std::string& limit = "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"0\"/>") {
  return "<joint name=\"" + name + "\" type=\"revolute\"><parent link=\"" + parent +
         "\"/><child link=\"" + child + "\"/>" + extra + limit + "</joint>\n";
}

std::string links(std::initializer_list<const char*> names) {
  std::string out;
  for (const char* n : names) out += std::string("<link name=\"") + n + "\"/>\n";
  return out;
}

std::string robot(const std::string& body) { return "<robot name=\"x\">\n" + body + "</robot>\n"; }

/// A two-joint chain a -> b -> c whose second joint gets `extra` and `limit`.
std::string chain_with(
    const std::string& extra,
    const std::string& limit = "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"0\"/>") {
  return robot(links({"a", "b", "c"}) + joint("j1", "a", "b") +
               joint("j2", "b", "c", extra, limit));
}

/// A cell of one robot with this model and the shipped capsules.
std::string cell_for(const TempDir& dir, const std::string& name, const std::string& model) {
  return dir.file(name,
                  "[robot]\nname = r1\nmodel = " + model + "\ncapsules = " + kCapsules +
                      "\nbase_xyz_m = 0, 0, 0\n");
}

TEST(HostileUrdf, LoopsInTheJointGraphAreRefusedByEveryCommand) {
  // Link b is the child of j1 and of j3 (a -> b -> c -> b); and a detached loop d -> e -> d next to
  // a valid root. Both used to make the leaf search or the parent walk run forever.
  TempDir dir;
  const std::string two_parents =
      dir.file("loop.urdf", robot(links({"a", "b", "c"}) + joint("j1", "a", "b") +
                                  joint("j2", "b", "c") + joint("j3", "c", "b")));
  const std::string detached =
      dir.file("detached.urdf", robot(links({"a", "b", "d", "e"}) + joint("j1", "a", "b") +
                                      joint("j4", "d", "e") + joint("j5", "e", "d")));
  for (const std::string& tip : {std::string(), std::string("c")}) {
    std::vector<std::string> args{"fk", "--robot", two_parents, "--q", "0,0"};
    if (!tip.empty()) args.insert(args.end(), {"--tip-link", tip});
    expect_bad_input(args, {two_parents, "link 'b'", "child of two joints", "'j1'", "'j3'"});
  }
  expect_bad_input({"fk", "--robot", detached, "--q", "0"},
                   {detached, "form a loop", "'j4'", "'j5'"});
  expect_bad_input({"fk", "--robot", detached, "--tip-link", "e", "--q", "0"},
                   {detached, "form a loop"});
  expect_bad_input({"fit-radii", "--urdf", two_parents, "--tip-link", "c"},
                   {two_parents, "child of two joints"});
  expect_bad_input({"candidates", "--cell", cell_for(dir, "cell.ini", "loop.urdf")},
                   {two_parents, "child of two joints"});
  expect_bad_input({"trajectory", "--cell", cell_for(dir, "cell2.ini", "detached.urdf"), "--out",
                    dir.path("t.csv")},
                   {detached, "form a loop"});
  const std::string self = dir.file(
      "self.urdf", robot(links({"a", "b"}) + joint("j1", "a", "b") + joint("j2", "b", "b")));
  expect_bad_input({"fk", "--robot", self, "--q", "0"}, {self, "joint 'j2'", "same link"});
}

TEST(HostileUrdf, DeepNestingIsRefusedBeforeTheXmlParser) {
  // 50,000 nested elements (350 KB) used to overflow the stack inside the XML parser. The scan
  // refuses it at the line of the element past kMaxXmlDepth; kMaxXmlDepth levels still parse.
  TempDir dir;
  auto nested = [](std::size_t depth) {
    std::string s = "<robot name=\"x\"><link name=\"a\"/>\n";
    for (std::size_t k = 1; k < depth; ++k) s += "<x>";
    for (std::size_t k = 1; k < depth; ++k) s += "</x>";
    return s + "</robot>\n";
  };
  const std::string deep = dir.file("deep.urdf", nested(50'000));
  expect_bad_input({"fk", "--robot", deep, "--q", "0"},
                   {deep + ":2", "nested deeper than " + std::to_string(kMaxXmlDepth)});
  // At the limit the scan passes and urdfdom reports the real problem (no joint).
  const std::string ok_depth = dir.file("limit.urdf", nested(kMaxXmlDepth));
  const CliRun r = cli_run({"fk", "--robot", ok_depth, "--q", "0"});
  EXPECT_EQ(r.rc, cli::kExitBadInput);
  EXPECT_FALSE(contains(r.err, "nested deeper")) << r.err;
  EXPECT_TRUE(contains(r.err, "no movable joint")) << r.err;
  // Nesting hidden in comments and CDATA does not count; quoted '>' does not end a tag.
  const std::string commented = dir.file(
      "comment.urdf",
      "<?xml version=\"1.0\"?>\n<!-- " + std::string(5000, '<') + " -->\n" +
          robot("<link name=\"a\" note=\"x > y\"/>\n" + links({"b"}) + joint("j1", "a", "b")));
  EXPECT_EQ(cli_run({"fk", "--robot", commented, "--q", "0"}).rc, 0);
}

TEST(HostileUrdf, NestingHiddenWhereTheScanAndTinyXmlEndAConstructDifferentlyIsCounted) {
  // Proves that the bounds scan ends every construct it skips where TinyXML (urdfdom's parser) ends
  // it. Each file hides 300,000 nested elements in text the old scan skipped but TinyXML reads as
  // markup, so TinyXML overflowed the stack (exit 139); now each is refused at line 1. TinyXML ends
  // "<?foo" (any "<?" but "<?xml") and "<." at their first '>'; "<?xml" at its first '>' outside
  // a version/encoding/standalone value; a comment at the first "-->" after "<!--" ("<!-->" does
  // not close it); and it reads "&#x...x1;" as one reference, whatever lies between, so a quote or
  // a "<!--" inside it opens nothing.
  TempDir dir;
  std::string a300k;
  for (int k = 0; k < 300'000; ++k) a300k += "<a>";
  const std::string tail = "\n" + robot(links({"l"}));
  const std::vector<std::pair<std::string, std::string>> files{
      {"pi.urdf", "<?foo >" + a300k + "?>" + tail},
      {"decl.urdf", "<?xml version=\"1.0\" >" + a300k + "?>" + tail},
      {"unknown.urdf", "<.x \">" + a300k + "\">" + tail},
      {"comment.urdf", "<!--> <x y=\"-->" + a300k + "\">" + tail},
      {"text_ref.urdf", "<robot name=\"x\">&#x<!--x1;" + a300k + "-->" + "</robot>\n"},
      {"value_ref.urdf", "<robot name=\"&#x\"x1;\">" + a300k + "\"</robot>\n"},
  };
  for (const auto& [name, text] : files) {
    const std::string path = dir.file(name, text);
    expect_bad_input({"fk", "--robot", path, "--q", "0"},
                     {path + ":1: urdf: elements nested deeper than " + std::to_string(kMaxXmlDepth)});
  }
  // A declaration whose end depends on the encoding TinyXML guesses is refused, not guessed.
  const std::string bom = dir.file("bom.urdf", "<?xml \xEF\xBB\xBFversion=\">\"?>" + tail);
  expect_bad_input({"fk", "--robot", bom, "--q", "0"}, {bom + ":1: urdf", "byte order mark"});
  // What real files hold still reads: a declaration with '>' in no value, a PI closed by its first
  // '>', a reference in a value.
  const std::string ok = dir.file(
      "ok.urdf", "<?xml version='1.0' encoding=\"UTF-8\" standalone=\"yes\"?>\n<?pi x?>\n" +
                     robot("<link name=\"a&#x41;&#66;\"/>\n" + links({"b"}) +
                           joint("j1", "aAB", "b")));
  const CliRun r = cli_run({"fk", "--robot", ok, "--q", "0"});
  EXPECT_EQ(r.rc, 0) << r.err;
}

TEST(HostileUrdf, TextThatIsNotUtf8IsRefusedBeforeTheXmlParser) {
  // TinyXML (inside urdfdom) takes a UTF-8 lead byte's length on trust: a character cut off by the
  // end of the file made it read past the text (found by fuzz_urdf; its reproducer is in
  // tests/fuzz/corpus/urdf/). Every malformed byte is refused at its line; real UTF-8 still loads.
  TempDir dir;
  const std::string valid = chain_with("<axis xyz=\"0 0 1\"/>");
  struct Case {
    const char* name;
    std::string text;
    long line;  // of the first bad byte
    const char* byte;
  };
  // chain_with puts the first joint, whose limit is the first "upper=", on line 5.
  const std::string cut = valid.substr(0, valid.find("upper=")) + "upper=\"\xCF";
  const std::string head = "<robot name=\"x\">\n<!-- ";
  const std::string tail = " -->\n</robot>\n";
  const std::vector<Case> cases{
      {"cut.urdf", cut, 5, "0xCF"},
      {"ff.urdf", "<robot name=\"x\">\n<link name=\"a\xFF\"/>\n</robot>\n", 2, "0xFF"},
      {"overlong.urdf", head + "\xC0\xAF" + tail, 2, "0xC0"},
      {"surrogate.urdf", head + "\xED\xA0\x80" + tail, 2, "0xED"},
      {"nul.urdf", head + "a" + std::string(1, '\0') + "b" + tail, 2, "(NUL)"},
  };
  for (const Case& c : cases) {
    const std::string path = dir.file(c.name, c.text);
    expect_bad_input({"fk", "--robot", path, "--q", "0,0"},
                     {path + ":" + std::to_string(c.line), c.byte, "UTF-8"});
  }
  const std::string accents =
      dir.file("accents.urdf", "<!-- Gr\xC3\xBC\xC3\x9F\xE2\x82\xAC \xF0\x9F\xA4\x96 -->\n" + valid);
  const CliRun r = cli_run({"fk", "--robot", accents, "--q", "0,0"});
  EXPECT_EQ(r.rc, 0) << r.err;
}

TEST(HostileUrdf, CountsAndSizesAreBounded) {
  // Too many elements, too many attributes on one element, too many links, a chain of more than
  // kMaxChainJoints joints, a cell of more than kMaxCellRobots robots, and a file larger than
  // kMaxUrdfBytes (a sparse file: refused from its size, before it is read).
  TempDir dir;
  std::string many = "<robot name=\"x\">";
  for (std::size_t k = 0; k <= kMaxXmlElements; ++k) many += "<e/>";
  const std::string elements = dir.file("elements.urdf", many + "</robot>");
  expect_bad_input({"fk", "--robot", elements, "--q", "0"},
                   {elements, "more than " + std::to_string(kMaxXmlElements) + " elements"});
  std::string attrs = "<robot name=\"x\"><link name=\"a\"";
  for (std::size_t k = 0; k <= kMaxXmlAttributes; ++k) attrs += " a" + std::to_string(k) + "=\"1\"";
  const std::string attributes = dir.file("attributes.urdf", attrs + "/></robot>");
  expect_bad_input({"fk", "--robot", attributes, "--q", "0"},
                   {attributes, std::to_string(kMaxXmlAttributes) + " attributes"});
  std::string body = links({"l0"});
  for (std::size_t k = 1; k <= kMaxUrdfLinks; ++k) {
    body += "<link name=\"l" + std::to_string(k) + "\"/>";
    body += joint("j" + std::to_string(k), "l" + std::to_string(k - 1), "l" + std::to_string(k));
  }
  const std::string huge_chain = dir.file("links.urdf", robot(body));
  expect_bad_input({"fk", "--robot", huge_chain, "--q", "0"},
                   {huge_chain, "at most " + std::to_string(kMaxUrdfLinks)});
  std::string long_chain = links({"l0"});
  for (std::size_t k = 1; k <= kMaxChainJoints + 1; ++k) {
    long_chain += "<link name=\"l" + std::to_string(k) + "\"/>";
    long_chain += joint("j" + std::to_string(k), "l" + std::to_string(k - 1), "l" + std::to_string(k));
  }
  const std::string joints = dir.file("joints.urdf", robot(long_chain));
  expect_bad_input({"fk", "--robot", joints, "--q", "0"},
                   {joints, "joints", "at most " + std::to_string(kMaxChainJoints)});
  std::string cell;
  for (std::size_t k = 0; k <= kMaxCellRobots; ++k) {
    cell += "[robot]\nname = r" + std::to_string(k) + "\nmodel = " + kUrdf + "\ncapsules = " +
            kCapsules + "\nbase_xyz_m = " + std::to_string(k) + ", 0, 0\n";
  }
  expect_bad_input({"candidates", "--cell", dir.file("robots.ini", cell)},
                   {"robots.ini:" + std::to_string(5 * kMaxCellRobots + 1), "[robot]",
                    "more than " + std::to_string(kMaxCellRobots) + " robots"});
  const std::string big = dir.file("big.urdf", "<robot name=\"x\">");
  std::filesystem::resize_file(big, kMaxUrdfBytes + 1);
  expect_bad_input({"fk", "--robot", big, "--q", "0"},
                   {big, "at most " + std::to_string(kMaxUrdfBytes)});
}

TEST(HostileUrdf, ByteOrderMarkAndLeadingBlanksStillMeanUrdf) {
  // A UTF-8 BOM before the XML used to send the file to the DH reader; with it (and blank lines)
  // the URDF gives exactly the output of the shipped file.
  TempDir dir;
  std::ifstream in(kUrdf);
  std::stringstream text;
  text << in.rdbuf();
  const std::string bom = dir.file("bom.urdf", "\xEF\xBB\xBF" + text.str());
  const std::string blank = dir.file("blank.urdf", "\n \t\r\n" + text.str());
  EXPECT_TRUE(is_urdf_file(bom));
  EXPECT_TRUE(is_urdf_file(blank));
  // The output after the "robot" path.
  auto fk_of = [](const std::string& robot_file) {
    const CliRun r = cli_run({"fk", "--robot", robot_file, "--q", "0.1,0.2,0.3,0.4,0.5,0.6"});
    EXPECT_EQ(r.rc, 0) << r.err;
    const std::size_t at = r.out.find("\"joints\"");
    return at == std::string::npos ? std::string() : r.out.substr(at);
  };
  const std::string ref = fk_of(kUrdf);
  ASSERT_FALSE(ref.empty());
  EXPECT_EQ(fk_of(bom), ref);
  EXPECT_EQ(fk_of(blank), ref);
  // A BOM before an INI file still means DH.
  EXPECT_FALSE(is_urdf_file(dir.file("bom.ini", "\xEF\xBB\xBF[robot]\n")));
}

TEST(HostileUrdf, BadJointValuesNameTheJointAndField) {
  // Each hostile joint: limits inverted, equal, missing lower or upper (urdfdom's 0), a child
  // element or the robot given twice (urdfdom reads one), negative
  // velocity, a mimic joint (its angle is not its own), a zero, non-unit or non-finite axis, an origin beyond kMaxJointOffset_m, NaN text
  // (urdfdom's message), duplicate link and joint names, a joint to a missing link, an unknown joint
  // type, two roots, a link with two parents and a loop. Each is named at the line of the joint or
  // link it is about (urdfdom's messages and the graph checks had no line).
  TempDir dir;
  struct Case {
    std::string name, urdf;
    std::vector<std::string> parts;
  };
  const std::string lim = "<limit lower=\"1\" upper=\"-1\" velocity=\"1\" effort=\"0\"/>";
  const std::vector<Case> cases{
      {"inverted",
       chain_with("<axis xyz=\"0 0 1\"/>", lim),
       {":6: joint 'j2' limit", "not below upper"}},
      {"equal",
       chain_with("<axis xyz=\"0 0 1\"/>",
                  "<limit lower=\"1\" upper=\"1\" velocity=\"1\" effort=\"0\"/>"),
       {"joint 'j2' limit", "lower 1 is not below upper 1"}},
      // A missing lower or upper is read by urdfdom as 0: [-2.9, 0] for a joint meant to turn
      // both ways. Named at the <limit>'s line.
      {"no_limits",
       chain_with("<axis xyz=\"0 0 1\"/>", "<limit velocity=\"1\" effort=\"0\"/>"),
       {":6: joint 'j2' limit", "no 'lower' attribute (urdfdom would read it as 0)"}},
      {"lower_only",
       chain_with("<axis xyz=\"0 0 1\"/>", "<limit lower=\"-2.9\" velocity=\"1\" effort=\"0\"/>"),
       {":6: joint 'j2' limit", "no 'upper' attribute"}},
      // What urdfdom reads one of and ignores the rest of, silently.
      {"two_limits",
       chain_with("<axis xyz=\"0 0 1\"/>",
                  "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"0\"/>"
                  "<limit lower=\"-3\" upper=\"3\" velocity=\"1\" effort=\"0\"/>"),
       {":6: joint 'j2'", "<limit> given twice"}},
      {"two_origins",
       chain_with("<origin xyz=\"0 0 1\"/><origin xyz=\"0 0 2\"/><axis xyz=\"0 0 1\"/>"),
       {"joint 'j2'", "<origin> given twice"}},
      // A joint named with a character reference is the joint urdfdom names: its facts are
      // found (the missing lower was passed over, limits [0, 1]), and the message names it decoded.
      {"entity_name",
       robot(links({"a", "b", "c"}) + joint("j1", "a", "b") +
             "<joint name=\"j&#95;2\" type=\"revolute\"><parent link=\"b\"/><child link=\"c\"/>"
             "<axis xyz=\"0 0 1\"/><limit upper=\"1\" velocity=\"1\" effort=\"0\"/></joint>\n"),
       {":6: joint 'j_2' limit", "no 'lower' attribute"}},
      {"two_robots",
       chain_with("<axis xyz=\"0 0 1\"/>") + "<robot name=\"y\"><link name=\"z\"/></robot>\n",
       {":8: urdf", "a second top-level element"}},
      {"velocity",
       chain_with("<axis xyz=\"0 0 1\"/>",
                  "<limit lower=\"-1\" upper=\"1\" velocity=\"-2\" effort=\"0\"/>"),
       {":6: joint 'j2' limit velocity", "-2"}},
      // A limit value that is not a finite number: urdfdom refuses it without a line ("velocity
      // value (nan) is not a valid float"); named at the <limit>'s line with the joint.
      {"nan_velocity",
       chain_with("<axis xyz=\"0 0 1\"/>",
                  "<limit lower=\"-1\" upper=\"1\" velocity=\"nan\" effort=\"0\"/>"),
       {":6: joint 'j2' <limit> velocity", "'nan' is not a finite number"}},
      {"inf_effort",
       chain_with("<axis xyz=\"0 0 1\"/>",
                  "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1e999\"/>"),
       {":6: joint 'j2' <limit> effort", "'1e999' is not a finite number"}},
      {"mimic",
       chain_with("<axis xyz=\"0 0 1\"/><mimic joint=\"j1\" multiplier=\"2\"/>"),
       {":6: joint 'j2' mimic", "follows joint 'j1'"}},
      {"zero_axis", chain_with("<axis xyz=\"0 0 0\"/>"), {":6: joint 'j2' axis", "not a unit vector"}},
      {"long_axis", chain_with("<axis xyz=\"0 0 2\"/>"), {"joint 'j2' axis", "(0 0 2)"}},
      {"inf_axis", chain_with("<axis xyz=\"0 0 1e999\"/>"), {"urdf", "j2"}},
      {"nan_origin", chain_with("<origin xyz=\"nan 0 0\"/><axis xyz=\"0 0 1\"/>"), {"urdf", "j2"}},
      {"far_origin",
       chain_with("<origin xyz=\"1e300 0 0\"/><axis xyz=\"0 0 1\"/>"),
       {"joint 'j2' origin", "at most 1000 m"}},
      {"dup_link",
       robot(links({"a", "b", "b"}) + joint("j1", "a", "b")),
       {":4: link 'b': given twice (first at line 3)"}},
      {"dup_joint",
       robot(links({"a", "b", "c"}) + joint("j1", "a", "b") + joint("j1", "b", "c")),
       {":6: joint 'j1': given twice (first at line 5)"}},
      {"bad_type",
       robot(links({"a", "b"}) +
             "<joint name=\"j1\" type=\"bogus\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"),
       {":4: joint 'j1' type: 'bogus' is not a joint type"}},
      {"missing_link", robot(links({"a", "b"}) + joint("j1", "a", "zz")),
       {":4: joint 'j1' child: no link named 'zz'"}},
      {"two_roots", robot(links({"a", "b", "c"}) + joint("j1", "a", "b")), {":4: urdf", "root"}},
      {"two_parents", robot(links({"a", "b", "c"}) + joint("j1", "a", "b") + joint("j2", "c", "b")),
       {":6: link 'b': is the child of two joints"}},
      {"loop", robot(links({"a", "b", "c"}) + joint("j1", "b", "c") + joint("j2", "c", "b")),
       {":4: link 'c': the joints", "form a loop"}},
      // What TinyXML reads otherwise than the scan would, so that the graph judged from the text
      // would not be urdfdom's (an unquoted <link name=Z /> and a reference decoded by a guessed
      // encoding each hid a loop, and the walk from the tip grew memory without bound), and a
      // duplicate attribute (TinyXML: "Error parsing Element.", no line).
      {"unquoted", robot(links({"a", "b"}) + "<link name=Z />\n" + joint("j1", "a", "b")),
       {":4: urdf: an attribute value without quotes"}},
      {"non_ascii_reference", robot(links({"a", "b"}) + joint("j&#xE9;", "a", "b")),
       {":4: urdf: the name 'j&#xE9;' holds a reference TinyXML reads its own way"}},
      // An unknown entity: TinyXML drops its '&' ("l&nbsp;1" was a line-0 mismatch).
      {"unknown_entity", robot(links({"a", "l&nbsp;1"}) + joint("j1", "a", "l&nbsp;1")),
       {":3: urdf: the name 'l&nbsp;1' holds a reference TinyXML reads its own way"}},
      {"duplicate_attribute",
       robot(links({"a", "b"}) +
             "<joint name=\"j1\" type=\"revolute\" type=\"fixed\"><parent link=\"a\"/></joint>\n"),
       {":4: urdf: attribute 'type' given twice"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir.file(c.name + ".urdf", c.urdf);
    std::vector<std::string> parts = c.parts;
    parts.push_back(path);
    expect_bad_input({"fk", "--robot", path, "--q", "0,0"}, parts);
  }
}

TEST(HostileUrdf, AnInputThatIsAFifoOrADeviceIsRefusedWithoutBlocking) {
  // Proves a model, capsule or cell input that is a FIFO or a device is exit 2 naming it, at once:
  // a FIFO without a writer blocked the open for ever (fk, candidates and the service hung), and
  // /dev/zero was read up to the line limit first.
  TempDir dir;
  const std::string fifo = dir.path("model.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& path : {fifo, std::string("/dev/zero")}) {
    expect_bad_input({"fk", "--robot", path, "--q", "0,0,0,0,0,0"},
                     {path, "is not a regular file (a device, FIFO or socket)"});
    expect_bad_input({"fk", "--robot", kUrdf, "--capsules", path, "--q", "0,0,0,0,0,0"},
                     {path, "is not a regular file"});
    expect_bad_input({"candidates", "--cell", path}, {path, "is not a regular file"});
  }
}

TEST(HostileFitRadii, AFileThatIsNotXmlIsNamedAsSuch) {
  // Proves fit-radii --urdf of a DH model (or an empty file) says what the file is not, where
  // TinyXML's "Error document empty" described a file that was not empty.
  TempDir dir;
  const std::string dh = CAPWATCH_SOURCE_DIR "/data/robots/irb120_dh.ini";
  expect_bad_input({"fit-radii", "--urdf", dh}, {dh + ": urdf: not XML (a URDF starts with '<'"});
  const std::string empty = dir.file("empty.urdf", " \n");
  expect_bad_input({"fit-radii", "--urdf", empty}, {empty + ": urdf: the file is empty"});
}

TEST(HostileDh, NonFiniteAndAbsurdValuesNameTheLine) {
  // A DH row with NaN, an infinite offset, equal limits, an offset beyond kMaxJointOffset_m, and a
  // joint name given twice (accepted before, as two joints "j").
  TempDir dir;
  const std::string head =
      "[robot]\nname = x\nconvention = standard\n[joint]\ntype = revolute\n"
      "alpha_rad = 0\nd_m = 0\ntheta_rad = 0\nvelocity_rad_s = 1\n";
  expect_bad_input(
      {"fk", "--robot", dir.file("nan.ini", head + "a_m = nan\nlower_rad = -1\nupper_rad = 1\n"),
       "--q", "0"},
      {"nan.ini:10", "[joint] a_m"});
  expect_bad_input(
      {"fk", "--robot", dir.file("inf.ini", head + "a_m = inf\nlower_rad = -1\nupper_rad = 1\n"),
       "--q", "0"},
      {"inf.ini:10", "[joint] a_m"});
  expect_bad_input(
      {"fk", "--robot", dir.file("eq.ini", head + "a_m = 0\nlower_rad = 1\nupper_rad = 1\n"), "--q",
       "0"},
      {"eq.ini:12", "[joint] upper_rad", "above the lower limit"});
  expect_bad_input(
      {"fk", "--robot", dir.file("far.ini", head + "a_m = 1e300\nlower_rad = -1\nupper_rad = 1\n"),
       "--q", "0"},
      {"far.ini:10", "[joint] a_m", "beyond the largest joint offset, 1000 m"});
  // A fixed angle in degrees by mistake (it was read as 90 rad): outside the limit model_angle.
  for (const auto& [key, line] : {std::pair<std::string, std::string>{"alpha_rad", ":6"},
                                  {"theta_rad", ":8"}}) {
    std::string text = head + "a_m = 0\nlower_rad = -1\nupper_rad = 1\n";
    text.replace(text.find(key + " = 0"), key.size() + 4, key + " = 90");
    expect_bad_input({"fk", "--robot", dir.file("deg.ini", text), "--q", "0"},
                     {"deg.ini" + line, "[joint] " + key,
                      "outside the limit model_angle = [-10, 10] rad"});
  }
  // In the standard convention a row's offset is the next joint's origin: the error names the row
  // that holds it, at its line, not the next joint (it did, without a line).
  expect_bad_input(
      {"fk", "--robot",
       dir.file("far_d.ini", head + "a_m = 0\nlower_rad = -1\nupper_rad = 1\n[joint]\n"
                             "type = revolute\nalpha_rad = 0\nd_m = -2e3\ntheta_rad = 0\n"
                             "velocity_rad_s = 1\na_m = 0\nlower_rad = -1\nupper_rad = 1\n"),
       "--q", "0,0"},
      {"far_d.ini:16", "[joint] d_m", "-2000 m"});
  expect_bad_input(
      {"fk", "--robot",
       dir.file("far_ad.ini", "[robot]\nname = x\nconvention = modified\n[joint]\ntype = revolute\n"
                              "alpha_rad = 0\nd_m = 800\ntheta_rad = 0\nvelocity_rad_s = 1\n"
                              "a_m = 800\nlower_rad = -1\nupper_rad = 1\n"),
       "--q", "0"},
      {"far_ad.ini:7", "[joint] d_m", "with a_m, an offset of 1131"});
  // Two joints of one name (a trajectory's columns and a cell's components are named by them).
  const std::string joint =
      "[joint]\nname = j\ntype = revolute\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\n"
      "velocity_rad_s = 1\na_m = 0.1\nlower_rad = -1\nupper_rad = 1\n";
  expect_bad_input(
      {"fk", "--robot",
       dir.file("dup.ini", "[robot]\nname = x\nconvention = standard\n" + joint + joint), "--q",
       "0,0"},
      {"dup.ini:15", "[joint] name", "'j' given twice"});
}

TEST(HostileModels, JointAnglesAreBoundedByJointAngleInEveryInput) {
  // Proves that limits::joint_angle bounds a revolute joint's limits in a URDF and in a DH file,
  // and the joint values given for a revolute or a continuous joint: limits of +-1e308 rad were
  // accepted (so fk at q = 1e300 passed them), and a continuous joint at q = 1e300 exited 0 although sin(1e300) means nothing. Each is refused naming the line and the field.
  TempDir dir;
  const std::string wide = dir.file(
      "wide.urdf", chain_with("<axis xyz=\"0 0 1\"/>",
                              "<limit lower=\"-1e308\" upper=\"1e308\" velocity=\"1\" effort=\"0\"/>"));
  expect_bad_input({"fk", "--robot", wide, "--q", "0,0"},
                   {wide + ":6: joint 'j2' limit lower", "outside the limit joint_angle = [-20, 20] rad"});
  const std::string dh = dir.file(
      "wide.ini", "[robot]\nname = x\nconvention = standard\n[joint]\ntype = revolute\n"
                  "alpha_rad = 0\nd_m = 0\ntheta_rad = 0\nvelocity_rad_s = 1\na_m = 0\n"
                  "lower_rad = -1\nupper_rad = 1e308\n");
  expect_bad_input({"fk", "--robot", dh, "--q", "0"},
                   {dh + ":12: [joint] upper_rad", "joint_angle = [-20, 20] rad"});
  const std::string turn = dir.file(
      "turn.urdf",
      robot(links({"a", "b"}) +
            "<joint name=\"t\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>"
            "<axis xyz=\"0 0 1\"/></joint>\n"));
  expect_bad_input({"fk", "--robot", turn, "--q", "1e300"}, {"--q[0] (t)", "joint_angle"});
  // At the bound a continuous joint still turns.
  EXPECT_EQ(cli_run({"fk", "--robot", turn, "--q", "20"}).rc, 0);
}

TEST(HostileFitRadii, AMeshDirThatIsNotADirectoryIsRefused) {
  // Proves that --mesh-dir is checked even when no mesh uses package://: a missing folder and a
  // device were accepted without a word.
  TempDir dir;
  const std::string urdf = dir.file("box.urdf", robot("<link name=\"base\"/><link name=\"a\">"
                                                      "<collision><geometry><box size=\"0.1 0.1 0.1\"/>"
                                                      "</geometry></collision></link>\n" +
                                                      joint("ja", "base", "a")));
  expect_bad_input({"fit-radii", "--urdf", urdf, "--mesh-dir", "/nonexistent"},
                   {"/nonexistent: --mesh-dir: no such directory"});
  expect_bad_input({"fit-radii", "--urdf", urdf, "--mesh-dir", "/dev/zero"},
                   {"/dev/zero: --mesh-dir: is not a directory"});
  EXPECT_EQ(cli_run({"fit-radii", "--urdf", urdf, "--mesh-dir", dir.path("")}).rc, 0);
}

TEST(HostileUrdf, AnEmptyUrdfAndAHugeOriginAreDescribedAsTheyAre) {
  // Proves two messages: an empty or blank .urdf given to --robot was read as a DH file
  // ("[robot]: missing section"), and an origin z of 1e308 was "an offset of inf m" (the norm
  // overflowed).
  TempDir dir;
  // Blank past the first 4096 bytes, and an extension in capitals, too (they were read as DH).
  for (const auto& [name, text] : std::vector<std::pair<std::string, std::string>>{
           {"empty.urdf", ""}, {"blank.urdf", " \n\t\n"}, {"long.urdf", std::string(5000, ' ')},
           {"caps.URDF", "\n"}}) {
    const std::string empty = dir.file(name, text);
    expect_bad_input({"fk", "--robot", empty, "--q", "0"}, {empty + ": urdf: the file is empty"});
  }
  const std::string far = dir.file(
      "far.urdf", chain_with("<origin xyz=\"0 0 1e308\"/><axis xyz=\"0 0 1\"/>"));
  expect_bad_input({"fk", "--robot", far, "--q", "0,0"}, {far, "offset of 1e+308 m"});
}

TEST(HostileUrdf, ADoctypeTheXmlParserEndsEarlyIsNamedAtItsLine) {
  // Proves that a DOCTYPE whose first '>' lies inside an internal subset's declaration or a quoted
  // literal is refused at its line: TinyXML ends the DOCTYPE there, reads the rest as text before
  // the root, and the file failed as "Could not find the 'robot' element", at no line. DOCTYPEs it
  // reads as the specification does are read, a '[' in a quoted literal too.
  TempDir dir;
  const std::string body = chain_with("<axis xyz=\"0 0 1\"/>");
  for (const std::string& doctype :
       {"<!DOCTYPE robot [<!ENTITY a \"b\">]>", "<!DOCTYPE robot [<!ENTITY a \"]\">]>",
        "<!DOCTYPE robot SYSTEM \"a>b\">"}) {
    const std::string cut =
        dir.file("cut.urdf", "<?xml version=\"1.0\"?>\n" + doctype + "\n" + body);
    expect_bad_input({"fk", "--robot", cut, "--q", "0,0"},
                     {cut + ":2: urdf: a DOCTYPE whose '>' inside a quoted value or an internal "
                            "subset"});
  }
  for (const std::string& doctype :
       {"<!DOCTYPE robot>", "<!doctype robot [ ]>", "<!DOCTYPE robot SYSTEM \"a[.dtd\">",
        "<!DOCTYPE robot PUBLIC \"-//x//[y\" \"z.dtd\">"}) {
    const std::string ok = dir.file("ok.urdf", doctype + "\n" + body);
    const CliRun r = cli_run({"fk", "--robot", ok, "--q", "0,0"});
    EXPECT_EQ(r.rc, 0) << doctype << ": " << r.err;
  }
}

TEST(HostileCell, MissingFilesNameTheCellLineAndBadBasesAreRefused) {
  // A missing model or capsule file is named with the cell line that names it; a NaN base pose,
  // duplicate robot names, a name that is not printable ASCII and a model with a loop are refused.
  TempDir dir;
  const std::string c1 =
      dir.file("c1.ini", "[robot]\nname = r1\nmodel = nope.urdf\ncapsules = " + kCapsules + "\n");
  expect_bad_input({"candidates", "--cell", c1}, {"c1.ini:3", "[robot] model", "nope.urdf"});
  const std::string c2 =
      dir.file("c2.ini", "[robot]\nname = r1\nmodel = " + kUrdf + "\n\ncapsules = none.ini\n");
  expect_bad_input({"candidates", "--cell", c2}, {"c2.ini:5", "[robot] capsules", "none.ini"});
  const std::string robot_text =
      "[robot]\nname = r1\nmodel = " + kUrdf + "\ncapsules = " + kCapsules + "\n";
  expect_bad_input(
      {"candidates", "--cell", dir.file("c3.ini", robot_text + "base_xyz_m = 0, nan, 0\n")},
      {"c3.ini:5", "[robot] base_xyz_m"});
  const std::string placed = robot_text + "base_xyz_m = 0, 0, 0\n";
  expect_bad_input(
      {"candidates", "--cell", dir.file("c4.ini", placed + "base_rpy_rad = 0, 0, inf\n")},
      {"c4.ini:6", "[robot] base_rpy_rad"});
  expect_bad_input({"candidates", "--cell", dir.file("c5.ini", placed + placed)},
                   {"c5.ini:7", "[robot] name", "given twice"});
  // A base angle in degrees by mistake: outside the named limit (it was taken as 90 rad).
  expect_bad_input(
      {"candidates", "--cell", dir.file("c6.ini", placed + "base_rpy_rad = 0, 0, 90\n")},
      {"c6.ini:6", "[robot] base_rpy_rad[2]", "outside the limit base_angle = [-10, 10] rad"});
  // A robot name with a control or a direction-changing character (U+202E), which would hide or
  // reorder what its protocol and log lines say: printable ASCII only.
  for (const std::string& name : {std::string("r\x01"), std::string("r\xe2\x80\xae" "1")}) {
    std::string text = placed;
    text.replace(text.find("name = r1"), 9, "name = " + name);
    expect_bad_input({"candidates", "--cell", dir.file("c7.ini", text)},
                     {"c7.ini:2", "[robot] name", "must be printable ASCII"});
  }
}

/// A binary STL: 80-byte header, the facet count, then 50 bytes per facet.
std::string binary_stl(std::uint32_t declared, const std::vector<std::array<float, 9>>& facets) {
  std::string s(80, ' ');
  s.append(reinterpret_cast<const char*>(&declared), 4);
  for (const auto& f : facets) {
    const float normal[3] = {0, 0, 1};
    s.append(reinterpret_cast<const char*>(normal), 12);
    s.append(reinterpret_cast<const char*>(f.data()), 36);
    s.append(2, '\0');
  }
  return s;
}

std::string one_link(const std::string& collision) {
  return robot("<link name=\"base\"/><link name=\"a\"><collision>" + collision +
               "</collision></link>\n" + joint("ja", "base", "a"));
}

TEST(HostileFitRadii, BadGeometryIsAnInputErrorNamingTheElement) {
  // A NaN vertex, a binary STL declaring four billion facets in 134 bytes, a Collada file with
  // 100,000 nested nodes (assimp's reader overflowed the stack on it), a zip archive, negative and
  // NaN box sizes, a negative cylinder, a zero mesh scale, and a chain without collision geometry.
  TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::string nan_stl = dir.file("nan.stl", binary_stl(1, {{0, 0, 0, 1, 0, 0, 0, nan, 0}}));
  const std::string absurd_stl =
      dir.file("absurd.stl", binary_stl(4'000'000'000u, {{0, 0, 0, 1, 0, 0, 0, 1, 0}}));
  const std::string ok_stl = dir.file("ok.stl", binary_stl(1, {{0, 0, 0, 0.1f, 0, 0, 0, 0.1f, 0}}));
  std::string collada =
      "<?xml version=\"1.0\"?>\n<COLLADA version=\"1.4.1\"><library_visual_scenes>"
      "<visual_scene id=\"s\">";
  for (int k = 0; k < 100'000; ++k) collada += "<node>";
  for (int k = 0; k < 100'000; ++k) collada += "</node>";
  const std::string deep_dae = dir.file(
      "deep.dae", collada + "</visual_scene></library_visual_scenes></COLLADA>\n");
  const std::string zae = dir.file("a.zae", std::string("PK\x03\x04", 4) + std::string(100, '\0'));
  struct Case {
    std::string name, collision;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases{
      {"nan_vertex",
       "<geometry><mesh filename=\"nan.stl\"/></geometry>",
       {nan_stl, "mesh vertex 2", "not finite"}},
      {"absurd_count",
       "<geometry><mesh filename=\"absurd.stl\"/></geometry>",
       {absurd_stl, "mesh"}},
      {"deep_collada",
       "<geometry><mesh filename=\"deep.dae\"/></geometry>",
       {deep_dae + ":2", "mesh", "nested deeper than " + std::to_string(kMaxXmlDepth)}},
      {"archive", "<geometry><mesh filename=\"a.zae\"/></geometry>", {zae, "compressed archive"}},
      {"negative_box",
       "<geometry><box size=\"0.1 -0.2 0.1\"/></geometry>",
       {"link 'a' collision 1 box size", "-0.2"}},
      {"nan_box", "<geometry><box size=\"0.1 nan 0.1\"/></geometry>", {"urdf", "nan"}},
      {"negative_cylinder",
       "<geometry><cylinder radius=\"-0.1\" length=\"0.2\"/></geometry>",
       {"link 'a' collision 1 cylinder radius"}},
      {"negative_sphere",
       "<geometry><sphere radius=\"-0.1\"/></geometry>",
       {"link 'a' collision 1 sphere radius"}},
      {"zero_scale",
       "<geometry><mesh filename=\"ok.stl\" scale=\"1 0 1\"/></geometry>",
       {"link 'a' collision 1 mesh scale"}},
      // A package path that climbs out of the package (it was resolved anywhere above it), and a
      // mesh name that is a folder (it was "not found").
      {"escape",
       "<geometry><mesh filename=\"package://p/../../../../etc/passwd\"/></geometry>",
       {"mesh filename", "steps out of its package with '..'"}},
      {"folder",
       "<geometry><mesh filename=\"sub\"/></geometry>",
       {"mesh filename", "'sub' is a directory, not a file"}},
  };
  std::filesystem::create_directories(dir.path("sub"));
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string urdf = dir.file(c.name + ".urdf", one_link(c.collision));
    expect_bad_input({"fit-radii", "--urdf", urdf}, c.parts);
  }
  const std::string none = dir.file("none.urdf", robot(links({"a", "b"}) + joint("j", "a", "b")));
  expect_bad_input({"fit-radii", "--urdf", none}, {none, "collision", "no link of the chain"});
  // The good mesh in the same form fits: the test files are what the refusals are about.
  const std::string good =
      dir.file("good.urdf", one_link("<geometry><mesh filename=\"ok.stl\"/></geometry>"));
  const CliRun r = cli_run({"fit-radii", "--urdf", good});
  EXPECT_EQ(r.rc, 0) << r.err;
}

TEST(HostileFitRadii, MeshHeaderCountsAreCheckedAgainstTheFileBeforeAssimp) {
  // Proves that what a mesh header claims is bounded before assimp allocates and loops over it: a
  // 113-byte PLY claiming 50,000,000 vertices ran 200 s and took 600 MB before assimp refused it;
  // one claiming 5,000,000 vertices but holding one was fitted as "points=5000000" (exit 0); a
  // binary PLY and a Collada array claiming more than their bytes hold. Each is now refused at its
  // header line within a second, and a complete PLY with a face list still fits.
  TempDir dir;
  const std::string head = "ply\nformat ascii 1.0\nelement vertex ";
  const std::string xyz = "\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string huge = dir.file("huge.ply", head + "50000000" + xyz + "end_header\n0 0 0\n");
  const std::string cut = dir.file("cut.ply", head + "5000000" + xyz + "end_header\n0 0 0\n");
  const std::string binary = dir.file(
      "binary.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000" + xyz +
                        "end_header\n" + std::string(12, '\0'));
  const std::string dae = dir.file(
      "count.dae", "<?xml version=\"1.0\"?>\n<COLLADA version=\"1.4.1\"><library_geometries>\n"
                   "<float_array id=\"a\" count=\"2000000000\">0 0 0</float_array>\n"
                   "</library_geometries></COLLADA>\n");
  const std::string good = dir.file(
      "good.ply", head + "3" + xyz + "element face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n0.1 0 0\n0 0.1 0\n3 0 1 2\n");
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases{
      {huge, {huge + ":3: mesh PLY header", "more than " + std::to_string(kMaxMeshVertices)}},
      {cut, {cut + ":3: mesh element vertex", "claims 5000000", "at most 1 (truncated)"}},
      {binary, {binary + ":3: mesh element vertex", "claims 1000", "at most 1 (truncated)"}},
      {dae, {dae + ":3: mesh count", "'2000000000'"}},
  };
  for (const auto& [mesh, parts] : cases) {
    SCOPED_TRACE(mesh);
    const std::string urdf = dir.file(
        "m.urdf", one_link("<geometry><mesh filename=\"" + mesh + "\"/></geometry>"));
    const auto start = std::chrono::steady_clock::now();
    expect_bad_input({"fit-radii", "--urdf", urdf}, parts);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  }
  const std::string urdf =
      dir.file("good.urdf", one_link("<geometry><mesh filename=\"good.ply\"/></geometry>"));
  const CliRun r = cli_run({"fit-radii", "--urdf", urdf});
  EXPECT_EQ(r.rc, 0) << r.err;
}

TEST(HostileFitRadii, ThirdPartyDescriptionStillFits) {
  // The bounds leave the ros-industrial IRB 120 description (URDF and STL meshes) untouched.
  if (!std::filesystem::exists(kThirdParty + "/irb120_3_58.urdf"))
    GTEST_SKIP() << "no " << kThirdParty;
  const auto fits = fit_radii(kThirdParty + "/irb120_3_58.urdf", kThirdParty, "base_link", "tool0");
  ASSERT_EQ(fits.size(), 7u);
  for (const FittedRadius& f : fits) {
    EXPECT_GT(f.num_points, 0u) << f.component;
    EXPECT_TRUE(std::isfinite(f.radius_m)) << f.component;
  }
}

}  // namespace
}  // namespace capwatch::kinematics
