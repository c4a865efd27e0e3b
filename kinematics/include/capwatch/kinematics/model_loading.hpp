#pragma once
// Loading serial chains from the two model formats: capwatch's DH INI files and URDF (urdfdom).

#include "capwatch/kinematics/serial_chain.hpp"

#include <cstddef>
#include <string>

namespace capwatch::kinematics {

/// Bounds on a URDF file, checked before urdfdom parses it, so that a hostile file is refused with
/// a message instead of exhausting the stack or the memory: the file size, the element nesting
/// depth, the number of elements, the attributes per element, and the links (and joints).
inline constexpr std::size_t kMaxUrdfBytes = 32u << 20;
inline constexpr std::size_t kMaxXmlDepth = 256;
inline constexpr std::size_t kMaxXmlElements = 200'000;
inline constexpr std::size_t kMaxXmlAttributes = 256;
inline constexpr std::size_t kMaxUrdfLinks = 10'000;

enum class DhConvention {
  standard,  ///< frame i from frame i-1: Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); joint i turns about z_{i-1}
  modified,  ///< Craig: Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i); joint i turns about z_i
};

/// A DH table in capwatch's INI format (README "Robot models"). Joint k's origin is the origin of the
/// frame its axis is the z axis of: frame k-1 (standard) or frame k (modified). The flange is the last
/// DH frame times the optional [flange] pose. Throws InputError naming file, line and key.
SerialChain load_dh_chain(const std::string& path);

/// A URDF serial chain from base_link to tip_link (urdfdom). Fixed joints are folded into the next
/// movable joint (or the flange); floating and planar joints are rejected. An empty base_link means
/// the root link; an empty tip_link means the single leaf below base_link, an error naming the
/// branching link when there is more than one. The tip link's frame is the flange. The joint graph
/// must be a tree (one parent joint per link, one root, no loop); axes must be unit vectors,
/// origins finite, limits lower < upper and velocities positive. Every violation, and every error
/// urdfdom reports, is an InputError naming the file and the joint or link.
SerialChain load_urdf_chain(const std::string& path, const std::string& base_link = {},
                            const std::string& tip_link = {});

/// True when the file is a URDF: its first non-blank character after an optional UTF-8 byte order
/// mark is '<' (XML); otherwise it is read as a DH INI file. The extension is not consulted, so a
/// renamed file loads as what it contains.
bool is_urdf_file(const std::string& path);

/// Either format, by content (is_urdf_file). base_link and tip_link apply to URDF only; passing
/// them with a DH file is an InputError.
SerialChain load_chain(const std::string& path, const std::string& base_link = {},
                       const std::string& tip_link = {});

}  // namespace capwatch::kinematics
