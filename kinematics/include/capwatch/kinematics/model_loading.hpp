#pragma once
// Loading serial chains from the two model formats: capwatch's DH INI files and URDF (urdfdom).

#include "capwatch/kinematics/serial_chain.hpp"

#include <string>

namespace capwatch::kinematics {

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
/// branching link when there is more than one. The tip link's frame is the flange.
SerialChain load_urdf_chain(const std::string& path, const std::string& base_link = {},
                            const std::string& tip_link = {});

/// True when the file is a URDF: its first non-blank character is '<' (XML); otherwise it is read as
/// a DH INI file. The extension is not consulted, so a renamed file loads as what it contains.
bool is_urdf_file(const std::string& path);

/// Either format, by content (is_urdf_file). base_link and tip_link apply to URDF only; passing
/// them with a DH file is an InputError.
SerialChain load_chain(const std::string& path, const std::string& base_link = {},
                       const std::string& tip_link = {});

}  // namespace capwatch::kinematics
