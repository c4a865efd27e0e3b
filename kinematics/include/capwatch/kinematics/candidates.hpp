#pragma once
// Candidate pairs: which component pairs of a cell the watchdog must test. Each stage only removes
// pairs; the geometric stages are conservative (never remove a pair that can touch), the sampled
// stage is an estimate (README "Candidate pairs").

#include "capwatch/core/backend.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <functional>
#include <iosfwd>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace capwatch::kinematics {

/// Every unordered pair (a < b) of n components: n (n - 1) / 2, in lexicographic order.
std::vector<PairIndex> all_pairs(std::size_t n);

/// Removes the cell's adjacent pairs (Cell::adjacent_pairs).
std::vector<PairIndex> without_adjacent(const Cell& cell, std::span<const PairIndex> pairs);

/// Removes pairs of one robot's moving capsules (links, tool) that overlap in every configuration:
/// the end of the first and the start of the second are joined by the links between them, so when
/// those rigid lengths sum to less than the two radii the capsules always intersect (the IRB 120:
/// link1-link3 across the 0.27 m link 2, link2-link4 across link 3, link4-link6 across link 5). Such
/// a pair is the robot's own structure, not a collision a capsule model can see; a watchdog testing
/// it would stop in every cycle. A static base capsule and a moving one are judged alike, from
/// joint 1's origin (fixed to the base): the IRB 120's foot overlaps links 2 and 3 always.
std::vector<PairIndex> without_always_overlapping(const Cell& cell, std::span<const PairIndex> pairs);

/// A world-fixed capsule that contains everything one component can sweep, over every joint value
/// (limits are ignored, which only makes it larger). A component whose endpoints never move is its
/// own bound; a moving one gets a sphere about the last joint origin of its robot that no joint
/// moves, with a radius from triangle inequalities along the chain (README "Candidate pairs").
std::vector<Capsule> reach_bounds(const Cell& cell);

/// Removes pairs whose reach bounds stay more than margin_m apart: they can never come within
/// margin_m of each other. Pairs within one robot share the sphere centre and are kept.
std::vector<PairIndex> without_unreachable(const Cell& cell, std::span<const PairIndex> pairs,
                                           double margin_m);

/// Draws one cell joint vector (num_joints values) into its argument.
using JointSampler = std::function<void(std::span<double> q)>;

/// The MoveIt-setup-assistant style estimate: evaluates `samples` configurations from sample_q and
/// removes the pairs whose signed surface distance (backend) stayed above margin_m in all of them.
/// min_distance_m, when given, receives the smallest distance seen per input pair. A sampling
/// estimate, not a proof: a pair can be close in a configuration that was not drawn.
std::vector<PairIndex> without_never_close(const Cell& cell, std::span<const PairIndex> pairs,
                                           DistanceBackend& backend, std::size_t samples,
                                           double margin_m, const JointSampler& sample_q,
                                           std::vector<double>* min_distance_m = nullptr);

/// Candidate-pair files: '#' comment lines, the header "a,b", then one pair of component names per
/// line ("r1.link3,r2.link5"). Written in the given order.
void write_candidate_pairs(std::ostream& out, const Cell& cell, std::span<const PairIndex> pairs,
                           const std::vector<std::string>& comment_lines = {});

/// Reads a candidate-pair file against the cell's component names; pairs come back with a < b, in
/// file order. Throws InputError naming file, line and field (header, a, b) for a missing or wrong
/// header, a wrong column count, an unknown component, a pair of a component with itself, a
/// duplicate pair.
std::vector<PairIndex> read_candidate_pairs(const std::string& path,
                                            std::span<const std::string> component_names);
std::vector<PairIndex> read_candidate_pairs(std::istream& in, const std::string& source,
                                            std::span<const std::string> component_names);

/// The conservative stages of `capwatch candidates`: every pair minus the adjacent ones, minus
/// those that always overlap, minus those whose reach bounds stay more than reach_margin_m apart
/// (a watchdog with a safety reserve S prunes at S: a pair that comes within S must be watched
/// for eq. (3) to keep S).
std::vector<PairIndex> conservative_candidates(const Cell& cell, double reach_margin_m = 0.0);

/// The candidate pairs of a file, or when path is empty conservative_candidates(cell,
/// reach_margin_m).
std::vector<PairIndex> load_candidates(const Cell& cell, const std::string& path,
                                       double reach_margin_m = 0.0);

/// Keeps only the pairs whose components belong to different robots.
std::vector<PairIndex> inter_robot_pairs(const Cell& cell, std::span<const PairIndex> pairs);

/// The pairs a ground truth judges for a watchdog on `watched`: those, and every pair of two
/// different robots' components whose reach bounds meet (without_unreachable, margin 0). A contact
/// is a contact whether or not a candidate file watches its pair: a file that leaves such a pair
/// out (a sampled stage, a hand-made file) gets a run judged missed, not contact-free. Sorted
/// (a, then b), each pair once; with the default candidates and scope inter it is `watched`.
std::vector<PairIndex> judged_pairs(const Cell& cell, std::span<const PairIndex> watched);

/// Two robots (indices into cell.robots(), first < second) whose reach bounds meet, so that they
/// can collide, but which no pair of `pairs` joins: the first such, in robot order; nullopt when
/// every robot pair that can meet is watched by at least one pair.
std::optional<std::pair<std::size_t, std::size_t>> unwatched_robot_pair(
    const Cell& cell, std::span<const PairIndex> pairs);

/// The pairs of two different robots' components whose reach bounds meet (without_unreachable,
/// margin 0: the pairs that can touch) and that `pairs` leaves out, sorted (a, then b). Empty for
/// the conservative candidates; a candidate file of a sampled stage or made by hand may leave such
/// pairs unwatched, which the commands that watch say in a note.
/// With margin_m > 0: the pairs whose reach bounds come within margin_m.
std::vector<PairIndex> unwatched_reachable_pairs(const Cell& cell, std::span<const PairIndex> pairs,
                                                 double margin_m = 0.0);

/// The note of unwatched_reachable_pairs(cell, pairs, safety_m) for the candidate pairs `pairs`
/// from `source`: empty when every pair that can come within safety_m (0: touch) is in `pairs`.
/// `remedy`, when given, replaces the note's closing parenthesis (what watches the pairs in
/// replay, evaluate and the service) by the caller's own.
std::string unwatched_pairs_note(const Cell& cell, std::span<const PairIndex> pairs,
                                 const std::string& source, double safety_m = 0.0,
                                 const std::string& remedy = {});

}  // namespace capwatch::kinematics
