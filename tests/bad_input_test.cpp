// The hostile-input catalogue (tests/data/bad/, made by scripts/make_bad_inputs.py): pmbuild must
// refuse each file with its exact message, exit status 1 (never a signal or a hang) and leave no
// file behind, not even a temporary one; skelpm containers also go through pm::load_container.
// Odd but valid geometry (tests/data/odd/) must be simplified around. Also: --memory-budget, and
// SIGINT during a build leaving nothing behind.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "gltf_text.h"
#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace pm::test {
namespace {

// Where a file is refused: on loading (pmbuild, pmview --headless and pmeval all refuse it with
// the same message) or only by pmbuild (it loads, but there is nothing to build from it).
enum Stage { kLoad, kBuilder };

struct Case {
  const char* file;
  const char* message;  // what the tools print after "TOOL: <path>: "
  Stage stage = kLoad;
};

// One row per file in tests/data/bad/ (CatalogueIsComplete checks both ways).
const Case kBad[] = {
    {"gltf_absurd_accessor_count.glb", "accessor 0 (mesh 0 primitive 0 POSITION): count 2000000000 is over the memory budget"},
    {"gltf_absurd_buffer_length.glb", "Invalid `byteLength'. Must be equal or less than binary size: `byteLength' = 1099511627776, binary size = 1460"},
    {"gltf_absurd_index_count.glb", "accessor 4 (mesh 0 primitive 0 indices): count 4294967295 is over the memory budget"},
    {"gltf_absurd_sparse_count.glb", "accessor 0 (mesh 0 primitive 0 POSITION): sparse count 1500000000 is not in 1..25"},
    {"gltf_accessor_count_past_bufferview.glb", "accessor 1 (mesh 0 primitive 0 NORMAL): byteOffset 0 + 26 elements of stride 12 run past bufferView 1 (300 bytes)"},
    {"gltf_accessor_missing.glb", "mesh 0 primitive 0 NORMAL: accessor 99 does not exist"},
    {"gltf_accessor_past_bufferview.glb", "accessor 0 (mesh 0 primitive 0 POSITION): byteOffset 200 + 25 elements of stride 12 run past bufferView 0 (300 bytes)"},
    {"gltf_anim_bad_interpolation.glb", "animation 0 sampler 0: unknown interpolation 'SMOOTH'"},
    {"gltf_anim_sampler_missing.glb", "animation 0 channel 0: sampler 4 does not exist"},
    {"gltf_anim_times_decrease.glb", "animation 0 sampler 0: key times decrease at key 1"},
    {"gltf_bin_chunk_past_end.glb", "GLB chunk 1 length 2147483632 runs past the end of the file (3056 bytes)"},
    {"gltf_bufferview_missing.glb", "accessor 0 (mesh 0 primitive 0 POSITION): bufferView 77 does not exist"},
    {"gltf_bufferview_past_buffer.glb", "accessor 4 (mesh 0 primitive 0 indices): bufferView 4 (offset 1100, length 100000) runs past buffer 0 (1460 bytes)"},
    {"gltf_cyclic_nodes.glb", "node 1 is part of a cycle in the node hierarchy"},
    {"gltf_draco_not_a_stream.glb", "mesh 0 primitive 0 KHR_draco_mesh_compression: Not a Draco file."},
    {"gltf_empty.glb", "empty file"},
    {"gltf_ibm_missing_accessor.glb", "skin 0 inverseBindMatrices: accessor 42 does not exist"},
    {"gltf_ibm_nan.glb", "accessor 5 (skin 0 inverseBindMatrices): non-finite value at element 1"},
    {"gltf_ibm_wrong_count.glb", "skin 0: inverseBindMatrices has 1 matrices for 2 joints"},
    {"gltf_index_past_vertex_count.glb", "accessor 4 (mesh 0 primitive 0 indices): index 99 at 7 is past the vertex count 25"},
    {"gltf_indices_float.glb", "accessor 4 (mesh 0 primitive 0 indices): stored as FLOAT, expected UNSIGNED_BYTE or UNSIGNED_SHORT or UNSIGNED_INT"},
    {"gltf_indices_not_triangles.glb", "mesh 0 primitive 0: 95 indices is not a whole number of triangles"},
    {"gltf_inf_position.glb", "accessor 0 (mesh 0 primitive 0 POSITION): non-finite value at element 3"},
    {"gltf_joint_past_skin.glb", "mesh 0 primitive 0 JOINTS_0 vertex 6: joint 7 is past skin 0's 2 joints"},
    {"gltf_json_chunk_past_end.glb", "GLB JSON chunk length 12224 runs past the end of the file (3056 bytes)"},
    {"gltf_json_garbage.gltf", "[json.exception.parse_error.101] parse error at line 1, column 44: syntax error while parsing object key - unexpected end of input; expected string literal"},
    {"gltf_json_nan_literal.glb", "[json.exception.parse_error.101] parse error at line 1, column 1218: syntax error while parsing value - invalid literal; last read: '0.5,N'"},
    {"gltf_json_not_object.gltf", "not a glTF file: no GLB magic 'glTF' and no JSON object"},
    {"gltf_nan_normal.glb", "accessor 1 (mesh 0 primitive 0 NORMAL): non-finite value at element 0"},
    {"gltf_nan_position.glb", "accessor 0 (mesh 0 primitive 0 POSITION): non-finite value at element 1"},
    {"gltf_nan_weight.glb", "accessor 3 (mesh 0 primitive 0 WEIGHTS_0): non-finite value at element 2"},
    {"gltf_no_meshes.glb", "no triangles to simplify (the input has no triangle primitive that a node instances)", kBuilder},
    {"gltf_no_triangles_points.glb", "no triangles to simplify (the input has no triangle primitive that a node instances)", kBuilder},
    {"gltf_node_child_missing.glb", "node 1: child 12 does not exist"},
    {"gltf_node_own_child.glb", "node 2 is its own child"},
    {"gltf_node_skin_missing.glb", "node 0: skin 3 does not exist"},
    {"gltf_node_two_parents.glb", "node 2 has two parents (0 and 1)"},
    {"gltf_normal_count_differs.glb", "accessor 1 (mesh 0 primitive 0 NORMAL): count 20 differs from POSITION count 25"},
    {"gltf_position_wrong_type.glb", "accessor 0 (mesh 0 primitive 0 POSITION): type is VEC2, expected VEC3"},
    {"gltf_scene_root_not_root.glb", "scene 0: node 2 is not a root"},
    {"gltf_skin_joint_node_missing.glb", "skin 0: joint node 30 does not exist"},
    {"gltf_skin_no_joints.glb", "skin 0 has no joints"},
    {"gltf_skinned_without_joints.glb", "mesh 0 primitive 0 is skinned by node 0 but has no JOINTS_0/WEIGHTS_0"},
    {"gltf_sparse_index_past_count.glb", "accessor 0 (mesh 0 primitive 0 POSITION): sparse index 200 is past the accessor count 25"},
    {"gltf_stride_too_small.glb", "accessor 0 (mesh 0 primitive 0 POSITION): byteStride 4 is smaller than an element (12 bytes)"},
    {"gltf_total_length_past_end.glb", "GLB header says 7152 bytes, the file has 3056 (truncated?)"},
    {"gltf_truncated.glb", "GLB header says 3056 bytes, the file has 1528 (truncated?)"},
    {"gltf_truncated_header.glb", "GLB header needs 12 bytes, the file has 10"},
    {"gltf_unknown_mode.glb", "mesh 0 primitive 0: unknown mode 9"},
    {"gltf_version_1_header.glb", "glTF 1.0 is not supported (GLB version 1; only glTF 2.0 is read)"},
    {"gltf_weight_negative.glb", "mesh 0 primitive 0 vertex 5: negative weight -0.250000"},
    {"gltf_wrong_magic.glb", "not a glTF file: no GLB magic 'glTF' and no JSON object"},
    // Found by fuzz_import (UBSan: memcpy from an empty POSITION accessor).
    {"fuzz_position_count_zero.glb", "accessor 1 (mesh 0 primitive 0 JOINTS_0): count 5 differs from POSITION count 0"},
    // Second round (issue 9): the JSON parse, external files, numbers that overflow floats,
    // dangling references.
    {"gltf_count_past_view_within_budget.glb", "accessor 0 (mesh 0 primitive 0 POSITION): byteOffset 0 + 100000000 elements of stride 12 run past bufferView 0 (300 bytes)"},
    {"gltf_json_deep_nesting.glb", "JSON nests arrays/objects deeper than 128 levels"},
    {"gltf_negative_byteoffset.glb", "bufferView 1: byteOffset -12 is negative"},
    {"gltf_node_translation_1e300.glb", "node 2 translation has a value too large for a float (1e+300)"},
    {"gltf_node_matrix_1e300.glb", "node 1 matrix has a value too large for a float (1e+300)"},
    {"gltf_scale_chain_overflow.glb", "node 2: its world transform in the rest pose is not finite (the chain of node transforms overflows a float)"},
    {"gltf_position_3e38.glb", "accessor 0 (mesh 0 primitive 0 POSITION): coordinate 3e+38 at element 3 is beyond +-1e18"},
    {"gltf_anim_translation_overflow.glb", "training pose 1 (animation 0 'bend' at 0.0625 s): the skinning matrix of joint node 1 'root' places vertices beyond +-1e18 (scale 1, translation 3e+38)", kBuilder},
    {"gltf_anim_cubic_tangents_3e38.glb", "training pose 1 (animation 0 'bend' at 6.25e+28 s): the skinning matrix of joint node 2 'tip' is not finite (the pose overflows a float)", kBuilder},
    {"gltf_anim_times_3e38.glb", "animation 0: key times span -3e+38 to 3e+38 s, which overflows a float"},
    {"gltf_skin_skeleton_missing.glb", "skin 0 skeleton: node 9 does not exist"},
    {"gltf_node_camera_missing.glb", "node 0: camera 4 does not exist"},
    {"gltf_texture_source_missing.glb", "texture 0: image 5 does not exist"},
    {"gltf_material_texture_missing.glb", "material 0 normalTexture: texture 3 does not exist"},
    {"gltf_light_missing.glb", "node 1 KHR_lights_punctual: light 2 does not exist"},
    {"gltf_uri_parent_dirs.gltf", "buffer 1 uri '../../../../../../../../etc/passwd': leaves the input's folder"},
    {"gltf_uri_percent_encoded.gltf", "buffer 1 uri '%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd': leaves the input's folder"},
    {"gltf_uri_absolute.gltf", "buffer 1 uri '/etc/passwd': absolute path; only files inside the input's folder are read"},
    {"gltf_uri_file_scheme.gltf", "buffer 1 uri 'file:///etc/passwd': names a scheme or drive ('file:'); only relative paths are read"},
    {"gltf_uri_directory.gltf", "buffer 1 uri '.': is a directory, not a regular file"},
    {"gltf_uri_missing.gltf", "buffer 1 uri 'missing.bin': cannot be resolved in the input's folder (No such file or directory)"},
    {"gltf_uri_bad_percent.gltf", "buffer 1 uri 'a%zz.bin': '%' not followed by two hex digits"},
    {"gltf_image_uri_outside.gltf", "image 0 uri '../../../secret.png': leaves the input's folder"},
    // Third round (issue 20): decoders (bounded before they allocate, their output checked like
    // uncompressed data), integers at full width, the problem named, dangling references.
    {"gltf_light_index_2pow32.glb", "nodes[1].extensions.KHR_lights_punctual.light: 4294967296 does not fit a 32-bit integer"},
    {"gltf_node_mesh_2pow32.glb", "nodes[0].mesh: 4294967296 does not fit a 32-bit integer"},
    {"gltf_draco_bufferview_2pow32.glb", "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression.bufferView: 4294967304 does not fit a 32-bit integer"},
    {"gltf_meshopt_count_2pow32.glb", "bufferViews[0].extensions.EXT_meshopt_compression.count: 4294967321 does not fit a 32-bit integer"},
    {"gltf_draco_120m_faces.glb", "mesh 0 primitive 0 KHR_draco_mesh_compression: the stream declares 120000000 faces and 360000000 points, more than its 27 bytes can hold"},
    {"gltf_meshopt_3g6_output.glb", "bufferView 1 EXT_meshopt_compression: byteLength 3501 cannot hold 225000000 elements of 16 bytes (ATTRIBUTES needs at least 56250033 bytes)"},
    {"gltf_draco_position_from_texcoord_id.glb", "mesh 0 primitive 0 KHR_draco_mesh_compression POSITION: stream attribute 3 (GENERIC, 4 float components) is not a POSITION attribute"},
    {"gltf_draco_joints_from_weights.glb", "mesh 0 primitive 0 KHR_draco_mesh_compression JOINTS_0: stream attribute 3 (GENERIC, 4 float components) does not match the accessor's integer components"},
    {"gltf_meshopt_ibm_not_affine.glb", "skin 0 inverseBindMatrices: matrix 1 is not affine (its last row is 0 0 0 2, not 0 0 0 1)"},
    {"gltf_ibm_not_affine.glb", "skin 0 inverseBindMatrices: matrix 0 is not affine (its last row is 0.5 0 0 1, not 0 0 0 1)"},
    {"gltf_draco_without_indices.glb", "mesh 0 primitive 0 KHR_draco_mesh_compression: the primitive has no indices accessor, but the stream's faces index its points (they cannot be kept without one)"},
    {"gltf_meshopt_undeclared.glb", "extensionsUsed lacks EXT_meshopt_compression, which bufferView 1 uses"},
    {"gltf_view_buffer_past_decoded.glb", "bufferView 5: buffer 2 does not exist"},
    {"gltf_scene_missing.glb", "scene 0 does not exist (the document has 0 scenes)"},
    {"gltf_instancing_accessor_past_view.glb", "accessor 8: byteOffset 0 + 4000000000 elements of stride 12 run past bufferView 8 (12 bytes)"},
    {"gltf_ibm_scale_1e30.glb", "training pose 0: the skinning matrix of joint node 1 'root' places vertices beyond +-1e18 (scale 1e+30, translation 0)", kBuilder},
    {"gltf_morph_target_empty.glb", "mesh 0 primitive 0 target 0 has no attributes (a morph target needs one)"},
    {"pm_version_trailing_space.glb", "SKELPM_progressive_mesh.version: '1.0 ' is not MAJOR.MINOR"},
    {"pm_version_plus_sign.glb", "SKELPM_progressive_mesh.version: '+1.0' is not MAJOR.MINOR"},
    {"pm_base_faces_missing.glb", "SKELPM_progressive_mesh.domains[0].primitives[0].baseFaces: missing"},
    {"pm_base_faces_past_faces.glb", "SKELPM_progressive_mesh.domains[0].primitives[0].baseFaces: 4 out of range [0, 3]"},
    {"pm_base_index_outside_primitive.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: base_indices[5]: wedge 9 outside primitive 0 [0, 5)"},
    {"pm_base_wedges_past_wedges.glb", "SKELPM_progressive_mesh.domains[0].primitives[0].baseWedges: 6 out of range [0, 5]"},
    {"pm_bufferview_none_for_data.glb", "SKELPM_progressive_mesh.domains[0].faces: no bufferView (-1) for 3 values"},
    {"pm_bufferview_out_of_range.glb", "SKELPM_progressive_mesh.domains[0].baseIndices: bufferView 99 out of range (12 bufferViews)"},
    {"pm_bufferview_strided.glb", "SKELPM_progressive_mesh.domains[0].corners: bufferView 7 has byteStride 8 (must be tightly packed)"},
    {"pm_bufferview_wrong_length.glb", "SKELPM_progressive_mesh.domains[0].faces: bufferView 6 has 8 bytes, expected 4 * 3"},
    {"pm_corner_coarse_mismatch.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: corners[0].coarse: wedge 1 but corner 4 holds wedge 2 at split 0"},
    {"pm_corner_fine_outside.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: corners[0].fine: wedge 11 outside primitive 0 (split 0)"},
    {"pm_corner_not_live.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: corners[0].corner: 7 is not in a live face slot at split 0"},
    {"pm_corner_offsets_not_zero.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: corner_offsets[0]: 1 (expected 0)"},
    {"pm_domains_not_array.glb", "SKELPM_progressive_mesh.domains: not an array"},
    {"pm_error_nan.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: errors[0]: nan (must be finite and >= 0)"},
    {"pm_error_negative.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: errors[0]: -1 (must be finite and >= 0)"},
    {"pm_face_offsets_past_faces.glb", "SKELPM_progressive_mesh.domains[0].faces: bufferView 9 has 12 bytes, expected 4 * 6"},
    {"pm_face_wedge_out_of_range.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: face_wedges[2]: wedge 99 out of range (5 wedges)"},
    {"pm_finest_differs_from_indices.glb", "SKELPM_progressive_mesh.domains[0].primitives[0]: the finest level has wedge 4 at corner 4, the primitive's indices accessor has 3"},
    {"pm_influence_sets_5.glb", "SKELPM_progressive_mesh.domains[0].influenceSets: 5 out of range [0, 4]"},
    {"pm_influence_sets_disagree.glb", "SKELPM_progressive_mesh.domains[0].primitives[0]: the primitive has 1 joint sets, the domain says 2"},
    {"pm_mesh_out_of_range.glb", "SKELPM_progressive_mesh.domains[0].primitives[0].mesh: 3 out of range [0, 0]"},
    {"pm_parent_out_of_range.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: parent[4]: wedge 5 out of range (5 wedges)"},
    {"pm_pose_axis_out_of_range.glb", "SKELPM_progressive_mesh.poses[1].axis: 3 out of range [0, 2]"},
    {"pm_pose_clip_without_clips.glb", "SKELPM_progressive_mesh.poses[2].clip: 0 out of range [0, -1]"},
    {"pm_pose_joint_out_of_range.glb", "SKELPM_progressive_mesh.poses[1].joint: 2 out of range [-1, 1]"},
    {"pm_pose_unknown_kind.glb", "SKELPM_progressive_mesh.poses[2].kind: unknown pose kind 'dance'"},
    {"pm_primitive_out_of_range.glb", "SKELPM_progressive_mesh.domains[0].primitives[0].primitive: 1 out of range [0, 0]"},
    {"pm_primitive_twice.glb", "SKELPM_progressive_mesh.domains[0].primitives[1]: mesh 0 primitive 0 is listed twice"},
    {"pm_primitives_empty.glb", "SKELPM_progressive_mesh.domains[0].primitives: not a non-empty array"},
    {"pm_skin_disagrees.glb", "SKELPM_progressive_mesh.domains[0].primitives[0]: the primitive is skinned with skin 0, the domain says -1"},
    {"pm_skin_out_of_range.glb", "SKELPM_progressive_mesh.domains[0].skin: 5 out of range [-1, 0]"},
    {"pm_version_major_3.glb", "SKELPM_progressive_mesh.stream: missing"},  // 2.x arrays under 3.0
    {"pm_version_missing.glb", "SKELPM_progressive_mesh.version: missing"},
    {"pm_version_not_major_minor.glb", "SKELPM_progressive_mesh.version: '1' is not MAJOR.MINOR"},
    {"pm_vsplit_count_absurd.glb", "SKELPM_progressive_mesh.domains[0].cornerOffsets: bufferView 6 has 8 bytes, expected 4 * 2147483647"},
    {"pm_vsplit_count_inconsistent.glb", "SKELPM_progressive_mesh.domains[0].cornerOffsets: bufferView 6 has 8 bytes, expected 4 * 3"},
    {"pm_vsplit_count_negative.glb", "SKELPM_progressive_mesh.domains[0].vsplitCount: -3 out of range [0, 2147483646]"},
    {"pm_vsplit_count_not_integer.glb", "SKELPM_progressive_mesh.domains[0].vsplitCount: not an integer"},
    {"pm_weights_not_normalised.glb", "SKELPM_progressive_mesh.domains[0]: progressive mesh: weights[1]: sum 0.75 (expected 1 within 1e-3)"},
};

// Damaged pmbuild batch manifests (tests/data/bad/manifest_*.json): a batch whose
// out/pmbuild-manifest.json is one of these warns "pmbuild: warning: MANIFEST: <message>;
// rebuilding everything" and builds every file (BadManifest).
const Case kBadManifest[] = {
    {"manifest_empty.json", "empty file"},
    {"manifest_syntax_error.json", "parse error at line 1, column 83: syntax error while parsing object - unexpected end of input; expected '}'"},
    {"manifest_not_object.json", "the manifest is an array, not a JSON object"},
    {"manifest_entry_not_object.json", "entry \"hand.glb\" is a string, not an object"},
    {"manifest_field_wrong_type.json", "entry \"hand.glb\": \"input\" is a number, not a string"},
    {"manifest_deep_nesting.json", "JSON nests arrays/objects deeper than 128 levels"},
    {"manifest_deep_entry.json", "entry \"old.glb\" is an array, not an object"},
    {"manifest_not_utf8.json", "parse error at line 1, column 7: syntax error while parsing object key - invalid string: ill-formed UTF-8 byte; last read: '\"hand\\xFF'; expected string literal"},
    {"manifest_trailing_garbage.json", "parse error at line 2, column 1: syntax error while parsing value - unexpected '}'; expected end of input"},
};

// Test names and failure lines show the file, not the struct's bytes.
void PrintTo(const Case& c, std::ostream* os) { *os << c.file; }

std::string bad_dir() { return std::string(PM_SOURCE_DIR) + "/tests/data/bad"; }
std::string odd_dir() { return std::string(PM_SOURCE_DIR) + "/tests/data/odd"; }

struct Spawned {
  bool exited = false;  // false: killed by a signal (or timed out)
  int status = -1;      // exit status, or the signal number
  bool timed_out = false;
  std::string output;   // stdout + stderr
};

// Runs argv with a wall-clock limit; when interrupt_after_ms >= 0, sends SIGINT after that long.
Spawned spawn(const std::vector<std::string>& args, int timeout_s = 120, int interrupt_after_ms = -1) {
  int pipefd[2];
  if (pipe(pipefd) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(pipefd[1], 1);
    dup2(pipefd[1], 2);
    close(pipefd[0]);
    close(pipefd[1]);
    signal(SIGINT, SIG_DFL);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(pipefd[1]);
  fcntl(pipefd[0], F_SETFL, O_NONBLOCK);
  Spawned run;
  const auto start = std::chrono::steady_clock::now();
  bool interrupted = false, done = false;
  int wstatus = 0;
  while (!done) {
    pollfd p{pipefd[0], POLLIN, 0};
    poll(&p, 1, 10);
    char buffer[4096];
    for (ssize_t n; (n = read(pipefd[0], buffer, sizeof buffer)) > 0;) run.output.append(buffer, size_t(n));
    const pid_t w = waitpid(pid, &wstatus, WNOHANG);
    if (w == pid) {
      done = true;
      break;
    }
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count();
    if (interrupt_after_ms >= 0 && !interrupted && ms >= interrupt_after_ms) {
      kill(pid, SIGINT);
      interrupted = true;
    }
    if (ms > timeout_s * 1000) {
      kill(pid, SIGKILL);
      waitpid(pid, &wstatus, 0);
      run.timed_out = true;
      done = true;
    }
  }
  char buffer[4096];
  for (ssize_t n; (n = read(pipefd[0], buffer, sizeof buffer)) > 0;) run.output.append(buffer, size_t(n));
  close(pipefd[0]);
  if (!run.timed_out && WIFEXITED(wstatus)) {
    run.exited = true;
    run.status = WEXITSTATUS(wstatus);
  } else if (WIFSIGNALED(wstatus)) {
    run.status = WTERMSIG(wstatus);
  }
  return run;
}

std::vector<std::string> folder_entries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  std::string name = info.param.file;
  for (char& c : name)
    if (!isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

class BadInput : public testing::TestWithParam<Case> {};

TEST_P(BadInput, PmbuildRefusesWithItsMessageAndLeavesNothing) {
  const Case& c = GetParam();
  const std::string input = bad_dir() + "/" + c.file;
  const std::string dir = temp_path(std::string("bad_") + c.file);
  fs::create_directories(dir);
  const std::string output = dir + "/out.glb";
  Spawned run = spawn({PM_PMBUILD, "-q", "-i", input, "-o", output, "--report", dir + "/report.json"});
  ASSERT_FALSE(run.timed_out) << c.file << ": pmbuild hung";
  ASSERT_TRUE(run.exited) << c.file << ": pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 1) << run.output;
  const std::string expected = "pmbuild: " + input + ": " + c.message;
  EXPECT_NE(run.output.find(expected), std::string::npos) << "expected: " << expected << "\ngot: " << run.output;
  EXPECT_EQ(run.output.find("AddressSanitizer"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("runtime error"), std::string::npos) << run.output;
  EXPECT_TRUE(folder_entries(dir).empty()) << c.file << ": pmbuild left " << folder_entries(dir).front();
}

TEST_P(BadInput, LibraryRefusesWithTheSameMessage) {
  const Case& c = GetParam();
  const std::string input = bad_dir() + "/" + c.file;
  const std::string expected = input + ": " + c.message;
  if (std::string(c.file).rfind("pm_", 0) == 0) {
    auto container = load_container(input);
    ASSERT_FALSE(container) << c.file << " loaded";
    EXPECT_EQ(container.error().message, expected);
    // The same bytes from memory: same message, with the name given.
    std::ifstream in(input, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto from_memory = load_container_from_memory(bytes.data(), bytes.size(), "mem.glb");
    ASSERT_FALSE(from_memory);
    EXPECT_EQ(from_memory.error().message, std::string("mem.glb: ") + c.message);
  } else {
    auto scene = load_scene(input);
    // Files the importer accepts are refused by pmbuild itself (nothing to build from them).
    if (c.stage == kBuilder) EXPECT_TRUE(scene) << c.file << ": " << scene.error().message;
    else if (!scene) EXPECT_EQ(scene.error().message, expected);
    else ADD_FAILURE() << c.file << " loaded";
  }
  // The tools' one load path gives the same message.
  auto opened = open_model(input);
  if (c.stage == kLoad) {
    ASSERT_FALSE(opened) << c.file << " opened";
    EXPECT_EQ(opened.error().message, expected);
  }
}

// pmeval ORIGINAL RESULT with the file as both: refused on loading, exit 1; never a signal or a hang.
TEST_P(BadInput, PmevalRefusesWithTheSameMessage) {
  const Case& c = GetParam();
  const std::string input = bad_dir() + "/" + c.file;
  Spawned run = spawn({PM_PMEVAL, "--samples", "10", "--frames", "1", "--random", "0", input, input});
  ASSERT_FALSE(run.timed_out) << c.file << ": pmeval hung";
  ASSERT_TRUE(run.exited) << c.file << ": pmeval died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.output.find("AddressSanitizer"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("runtime error"), std::string::npos) << run.output;
  if (c.stage != kLoad) return;  // loads: what pmeval makes of it is not a refusal
  EXPECT_EQ(run.status, 1) << run.output;
  const std::string expected = "pmeval: " + input + ": " + c.message;
  EXPECT_NE(run.output.find(expected), std::string::npos) << "expected: " << expected << "\ngot: " << run.output;
}

#ifdef PM_PMVIEW
// pmview --headless: a file that fails to load (a damaged container included) is an error with
// the reader's message, the file named once; a file only pmbuild refuses is shown without a crash.
TEST_P(BadInput, PmviewHeadlessRefusesWithTheSameMessage) {
  const Case& c = GetParam();
  const std::string input = bad_dir() + "/" + c.file;
  Spawned run = spawn({PM_PMVIEW, "--headless", "--frames", "2", "--size", "32x32", input});
  ASSERT_FALSE(run.timed_out) << c.file << ": pmview hung";
  ASSERT_TRUE(run.exited) << c.file << ": pmview died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.output.find("AddressSanitizer"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("runtime error"), std::string::npos) << run.output;
  if (c.stage != kLoad) return;
  EXPECT_EQ(run.status, 1) << run.output;
  const std::string expected = "pmview: " + input + ": " + c.message;
  EXPECT_NE(run.output.find(expected), std::string::npos) << "expected: " << expected << "\ngot: " << run.output;
  EXPECT_EQ(run.output.find(input), run.output.rfind(input)) << "file named twice: " << run.output;
}
#endif

INSTANTIATE_TEST_SUITE_P(Catalogue, BadInput, testing::ValuesIn(kBad), case_name);

TEST(BadInputCatalogue, IsCompleteAndLargeEnough) {
  std::set<std::string> rows, files;
  for (const Case& c : kBad) rows.insert(c.file);
  for (const Case& c : kBadManifest) rows.insert(c.file);
  for (const std::string& f : folder_entries(bad_dir()))
    if (f != "pm_valid.glb") files.insert(f);
  EXPECT_EQ(rows, files) << "tests/data/bad/ and kBad + kBadManifest differ: regenerate with scripts/make_bad_inputs.py and update the table";
  EXPECT_GE(rows.size(), 25u);
}

// The container the pm_* cases mutate is itself sound, so each one fails for its own defect.
TEST(BadInputCatalogue, TheContainerTheMutationsStartFromLoads) {
  auto c = load_container(bad_dir() + "/pm_valid.glb");
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c->domains.size(), 1u);
  EXPECT_EQ(c->domains[0].vsplit_count(), 1u);
  EXPECT_EQ(c->domains[0].corners.size(), 1u);
  EXPECT_EQ(c->training_poses.size(), 2u);
}

class OddInput : public testing::TestWithParam<std::string> {};

TEST_P(OddInput, IsSimplifiedAround) {
  const std::string input = odd_dir() + "/" + GetParam();
  const std::string dir = temp_path("odd_" + GetParam());
  fs::create_directories(dir);
  Spawned run = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/out.glb", "--report", dir + "/report.json"});
  ASSERT_TRUE(run.exited) << "signal " << run.status << "\n" << run.output;
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_EQ(run.output.find("runtime error"), std::string::npos) << run.output;  // sanitizer builds
  auto c = load_container(dir + "/out.glb");
  ASSERT_TRUE(c) << c.error().message;
  std::ifstream in(dir + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  const auto& d = report["domains"][0];
  EXPECT_LT(d["triangles_base"].get<int>(), d["triangles_finest"].get<int>() / 2) << "not simplified";
  EXPECT_GT(d["levels"].size(), 10u);
  std::set<std::string> left;
  for (const std::string& f : folder_entries(dir)) left.insert(f);
  EXPECT_EQ(left, (std::set<std::string>{"out.glb", "report.json"}));
}

INSTANTIATE_TEST_SUITE_P(Catalogue, OddInput,
                         testing::Values("odd_non_manifold_edges.glb", "odd_degenerate_faces.glb",
                                         "odd_duplicate_faces.glb", "odd_isolated_vertices.glb",
                                         "odd_weights_sum_zero.glb", "odd_weights_sum_zero_far.glb",
                                         "odd_meshopt_declared_unused.glb", "odd_draco_grid.glb",
                                         "odd_meshopt_normals.glb", "odd_weights_in_fifth_set.glb",
                                         "odd_morph_texcoord_only.glb", "odd_images_hostile.glb"),
                         [](const testing::TestParamInfo<std::string>& info) {
                           return info.param.substr(4, info.param.size() - 8);
                         });

// A valid model no triangle of which has area: every tool takes it, pmbuild passing it through
// unsimplified with a warning in each output mode, the outputs as valid as the input.
TEST(OddInputZeroArea, PassesThroughWithAWarning) {
  const std::string input = odd_dir() + "/odd_zero_area_mesh.glb";
  const std::string dir = temp_path("odd_zero_area");
  fs::create_directories(dir);
  const std::vector<std::vector<std::string>> modes = {{}, {"--ratio", "0.25"}, {"--target-tris", "10"}, {"--lods", "0.5,0.1"}};
  for (std::size_t m = 0; m < modes.size(); ++m) {
    const std::string out = dir + "/out" + std::to_string(m) + ".glb";
    std::vector<std::string> args = {PM_PMBUILD, "-i", input, "-o", out};
    args.insert(args.end(), modes[m].begin(), modes[m].end());
    Spawned run = spawn(args);
    ASSERT_TRUE(run.exited) << run.output;
    ASSERT_EQ(run.status, 0) << run.output;
    EXPECT_NE(run.output.find("pmbuild: warning: " + input + ": all 72 triangles have zero area: nothing to simplify, "
                              "the model is passed through unsimplified"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find(": 72 -> 72 triangles"), std::string::npos) << run.output;
    auto scene = load_scene(out);
    ASSERT_TRUE(scene) << scene.error().message;
    std::size_t triangles = 0;
    for (const Primitive& p : scene->primitives) triangles += p.indices.size() / 3;
    EXPECT_EQ(triangles, 72u) << out;
  }
#ifdef PM_PMVIEW
  Spawned view = spawn({PM_PMVIEW, "--headless", "--frames", "2", "--size", "32x32", dir + "/out0.glb"});
  ASSERT_TRUE(view.exited) << view.output;
  EXPECT_EQ(view.status, 0) << view.output;
#endif
}

// A skinned grid of n x n quads (2 joints) as .gltf text, written to `path`; with `uri`, its
// buffer is that external file (written beside it unless `write_bin` is false). Returns the
// buffer's bytes.
std::string write_grid(const std::string& path, int n, const std::string& uri = "", bool write_bin = true) {
  GltfText g;
  std::vector<float> pos, nrm, wgt;
  std::vector<uint8_t> jnt;
  std::vector<uint32_t> idx;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      const float u = float(x) / float(n), v = float(y) / float(n);
      pos.insert(pos.end(), {u, v, 0.05f * std::sin(9.0f * u) * std::cos(7.0f * v)});
      nrm.insert(nrm.end(), {0.0f, 0.0f, 1.0f});
      jnt.insert(jnt.end(), {0, 1, 0, 0});
      wgt.insert(wgt.end(), {1.0f - u, u, 0.0f, 0.0f});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = uint32_t(y * (n + 1) + x), r = uint32_t(n + 1);
      idx.insert(idx.end(), {a, a + 1, a + r + 1, a, a + r + 1, a + r});
    }
  const int p = g.floats(pos, "VEC3"), no = g.floats(nrm, "VEC3"), j = g.data(jnt, GltfText::kUByte, "VEC4"),
            w = g.floats(wgt, "VEC4"), i = g.data(idx, GltfText::kUInt, "SCALAR");
  const int ibm = g.floats({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -0.5f, 0, 0, 1},
                           "MAT4");
  const std::string body =
      "\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}],\"nodes\":[{\"mesh\":0,\"skin\":0},{\"children\":[2]},"
      "{\"translation\":[0.5,0,0]}],\"skins\":[{\"joints\":[1,2],\"inverseBindMatrices\":" + std::to_string(ibm) +
      "}],\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) + ",\"NORMAL\":" +
      std::to_string(no) + ",\"JOINTS_0\":" + std::to_string(j) + ",\"WEIGHTS_0\":" + std::to_string(w) +
      "},\"indices\":" + std::to_string(i) + "}]}]";
  std::ofstream(path) << (uri.empty() ? g.json(body) : g.json_external(body, uri));
  if (!uri.empty() && write_bin)
    std::ofstream(fs::path(path).parent_path() / uri, std::ios::binary) << g.bin();
  return g.bin();
}

TEST(ResourceLimits, MemoryBudgetOptionRefusesBeforeAllocating) {
  // 999999 positions without a bufferView (zeros): a tiny file declaring 12 MB of vertex data.
  GltfText g;
  const int p = g.accessor(-1, GltfText::kFloat, 999999, "VEC3");
  const std::string dir = temp_path("budget");
  fs::create_directories(dir);
  const std::string input = dir + "/declared.gltf";
  std::ofstream(input) << g.json("\"nodes\":[{\"mesh\":0}],\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" +
                                 std::to_string(p) + "}}]}]");
  Spawned tight = spawn({PM_PMBUILD, "-q", "--memory-budget", "8", "-i", input, "-o", dir + "/out.glb"});
  ASSERT_TRUE(tight.exited) << tight.output;
  EXPECT_EQ(tight.status, 1);
  EXPECT_NE(tight.output.find("accessor 0 (mesh 0 primitive 0 POSITION): count 999999 is over the memory budget"),
            std::string::npos) << tight.output;
  // Within the default budget it imports, and having no area it passes through with a warning.
  Spawned roomy = spawn({PM_PMBUILD, "-i", input, "-o", dir + "/out.glb"});
  ASSERT_TRUE(roomy.exited) << roomy.output;
  EXPECT_EQ(roomy.status, 0) << roomy.output;
  EXPECT_NE(roomy.output.find("warning: " + input + ": all 333333 triangles have zero area: nothing to simplify, the model is passed through unsimplified"),
            std::string::npos) << roomy.output;
  fs::remove(dir + "/out.glb");
  Spawned bad = spawn({PM_PMBUILD, "--memory-budget", "0", "-i", input, "-o", dir + "/out.glb"});
  EXPECT_EQ(bad.status, 1) << bad.output;
  std::set<std::string> left;
  for (const std::string& f : folder_entries(dir)) left.insert(f);
  EXPECT_EQ(left, std::set<std::string>{"declared.gltf"});
}

// The gate's JSON pass is linear in the document: 200000 objects in one array load in a fraction
// of a second (nlohmann's DOM parser with a callback, used before, rescanned the array after each
// object: 22 s here).
TEST(ResourceLimits, ManySmallObjectsParseInLinearTime) {
  std::string text = "{\"asset\":{\"version\":\"2.0\"},\"extras\":[{}";
  for (int i = 1; i < 200000; ++i) text += ",{}";
  text += "]}";
  const auto start = std::chrono::steady_clock::now();
  auto scene = load_scene_from_memory(text.data(), text.size(), "objects.gltf");
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(scene) << scene.error().message;
  EXPECT_TRUE(scene->primitives.empty());
  EXPECT_LT(ms, 3000);
}

// Escapes in a document's strings change nothing the gate finds: each pair differs only in
// that; each document's message names what the gate refuses, or the first thing tinygltf or the
// importer does.
TEST(ResourceLimits, TheGateReadsEscapedAndPlainTextAlike) {
  auto message = [](const std::string& text) {
    auto scene = load_scene_from_memory(text.data(), text.size(), "mem.gltf");
    return scene ? std::string("loads") : scene.error().message;
  };
  const std::string plain = "\"generator\":\"x\"", escaped = "\"generator\":\"\\u0078\\n\"";
  for (const std::string& generator : {plain, escaped}) {
    SCOPED_TRACE(generator);
    const std::string asset = "\"asset\":{\"version\":\"2.0\"," + generator + "}";
    EXPECT_EQ(message("{" + asset + ",\"bufferViews\":[{\"buffer\":0,\"byteLength\":4,\"byteOffset\":-12}]}"),
              "mem.gltf: bufferView 0: byteOffset -12 is negative");
    EXPECT_EQ(message("{" + asset + ",\"accessors\":[{\"count\":-1.5e2}]}"), "mem.gltf: accessor 0: count -150.0 is negative");
    // A key given twice counts with its last value.
    EXPECT_EQ(message("{" + asset + ",\"accessors\":[{\"count\":-1,\"count\":1,\"sparse\":{\"indices\":{\"byteOffset\":-4}}}]}"),
              "mem.gltf: accessor 0 sparse indices: byteOffset -4 is negative");
    EXPECT_EQ(message("{" + asset + ",\"extensionsRequired\":[\"EXT_x\"],\"extensionsRequired\":[\"KHR_mesh_quantization\"]}"),
              "loads");
    EXPECT_EQ(message("{" + asset + ",\"extras\":[1e400]}"), "mem.gltf: [json.exception.out_of_range.406] number overflow parsing '1e400'");
    EXPECT_EQ(message("{" + asset + ",\"extras\":" + std::string(129, '[') + std::string(129, ']') + "}"),
              "mem.gltf: JSON nests arrays/objects deeper than 128 levels");
    EXPECT_EQ(message("{\"asset\":{\"version\":\"1.0\"," + generator + "},\"extras\":" + std::string(200, '[') + "}"),
              "mem.gltf: JSON nests arrays/objects deeper than 128 levels");  // a syntax error past the depth
    EXPECT_EQ(message("{\"asset\":{\"version\":\"1.0\"," + generator + "},\"extras\":" + std::string(200, '[') +
                      std::string(200, ']') + "}"),
              "mem.gltf: glTF 1.0 is not supported (only glTF 2.0 is read)");
  }
  // An escape where the gate reads the value.
  EXPECT_EQ(message("{\"asset\":{\"version\":\"\\u0031.0\"}}"), "mem.gltf: glTF 1.0 is not supported (only glTF 2.0 is read)");
  EXPECT_EQ(message("{\"asset\":{\"version\":\"2.0\"},\"bufferViews\":[{\"byte\\u004Fffset\":-5}]}"),
            "mem.gltf: bufferView 0: byteOffset -5 is negative");
  EXPECT_EQ(message("{\"asset\":{\"version\":\"2.0\"},\"extensionsRequired\":[\"EXT_\\u0066oo\"]}"),
            "mem.gltf: extensionsRequired lists EXT_foo, which is not supported");
  // Malformed UTF-8 and a lone surrogate are nlohmann's to name, wherever they are.
  EXPECT_NE(message("{\"asset\":{\"version\":\"2.0\",\"generator\":\"\xC0\x80\"}}").find("parse_error.101"), std::string::npos);
  EXPECT_NE(message("{\"asset\":{\"version\":\"2.0\",\"generator\":\"\\ud83d\"}}").find("parse_error.101"), std::string::npos);
  EXPECT_EQ(message("{\"asset\":{\"version\":\"2.0\",\"generator\":\"\xE2\x82\xAC\"}}"), "loads");
}

// ---------------------------------------------------------------------------- the filesystem

// A fresh folder under the test temp dir.
std::string fresh_dir(const std::string& name) {
  const std::string dir = temp_path(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(ExternalFiles, AnExternalBufferInsideTheFolderLoads) {
  const std::string dir = fresh_dir("ext_ok");
  fs::create_directories(dir + "/sub");
  const std::string bin = write_grid(dir + "/sub/model.gltf", 4, "..%2Fsub%2Fgrid%20data.bin", false);
  std::ofstream(dir + "/sub/grid data.bin", std::ios::binary) << bin;  // %20: the decoded name has a space
  auto scene = load_scene(dir + "/sub/model.gltf");
  ASSERT_TRUE(scene) << scene.error().message;
  EXPECT_EQ(scene->primitives.at(0).positions.size(), 25u);
  // A symlink inside the folder to a file inside it is followed (real paths compared).
  fs::create_symlink("grid data.bin", dir + "/sub/link.bin");
  write_grid(dir + "/sub/linked.gltf", 4, "link.bin", false);
  EXPECT_TRUE(load_scene(dir + "/sub/linked.gltf"));
}

TEST(ExternalFiles, ASymlinkLeavingTheFolderIsRefused) {
  const std::string dir = fresh_dir("ext_symlink");
  fs::create_directories(dir + "/in");
  const std::string bin = write_grid(dir + "/in/model.gltf", 4, "escape.bin", false);
  std::ofstream(dir + "/outside.bin", std::ios::binary) << bin;
  fs::create_symlink("../outside.bin", dir + "/in/escape.bin");
  auto scene = load_scene(dir + "/in/model.gltf");
  ASSERT_FALSE(scene);
  EXPECT_EQ(scene.error().message, dir + "/in/model.gltf: buffer 0 uri 'escape.bin': leaves the input's folder");
}

TEST(ExternalFiles, AFifoIsRefusedWithoutBlocking) {
  const std::string dir = fresh_dir("ext_fifo");
  write_grid(dir + "/model.gltf", 4, "pipe.bin", false);
  ASSERT_EQ(mkfifo((dir + "/pipe.bin").c_str(), 0600), 0);
  Spawned run = spawn({PM_PMBUILD, "-q", "-i", dir + "/model.gltf", "-o", dir + "/out.glb"}, 20);
  ASSERT_FALSE(run.timed_out) << "pmbuild blocked on the FIFO";
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("buffer 0 uri 'pipe.bin': is a FIFO (named pipe), not a regular file"), std::string::npos)
      << run.output;
  EXPECT_FALSE(fs::exists(dir + "/out.glb"));
}

TEST(ExternalFiles, OnlyTheDeclaredBytesOfAHugeFileAreRead) {
  // A 6 GiB sparse file whose first bytes are the buffer: only byteLength bytes may be read.
  const std::string dir = fresh_dir("ext_sparse");
  const std::string bin = write_grid(dir + "/model.gltf", 4, "huge.bin");
  fs::resize_file(dir + "/huge.bin", uintmax_t(6) << 30);
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  auto scene = load_scene(dir + "/model.gltf");
  getrusage(RUSAGE_SELF, &after);
  ASSERT_TRUE(scene) << scene.error().message;
  EXPECT_EQ(scene->primitives.at(0).positions.size(), 25u);
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 512 * 1024) << "KB of peak memory grew while loading";
  // The declared length is charged against the budget before anything is read.
  LoadOptions tight;
  const std::size_t document = std::size_t(fs::file_size(dir + "/model.gltf"));
  tight.memory_budget = document + 100;
  auto refused = load_scene(dir + "/model.gltf", tight);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message, dir + "/model.gltf: buffer 0 uri 'huge.bin': byteLength " + std::to_string(bin.size()) +
                                         " is over the memory budget (100 bytes left)");
}

TEST(ExternalFiles, AShorterFileThanDeclaredIsRefused) {
  const std::string dir = fresh_dir("ext_short");
  const std::string bin = write_grid(dir + "/model.gltf", 4, "short.bin", false);
  std::ofstream(dir + "/short.bin", std::ios::binary) << bin.substr(0, 100);
  auto scene = load_scene(dir + "/model.gltf");
  ASSERT_FALSE(scene);
  EXPECT_EQ(scene.error().message, dir + "/model.gltf: buffer 0 uri 'short.bin': the file has 100 bytes, the document declares " +
                                       std::to_string(bin.size()));
}

TEST(ExternalFiles, InMemoryInputReadsNoFile) {
  const std::string dir = fresh_dir("ext_memory");
  write_grid(dir + "/model.gltf", 4, "grid.bin");
  std::ifstream in(dir + "/model.gltf");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto scene = load_scene_from_memory(text.data(), text.size(), "mem.gltf");
  ASSERT_FALSE(scene);
  EXPECT_EQ(scene.error().message, "mem.gltf: buffer 0 uri 'grid.bin': external file, not read for in-memory input");
}

TEST(ExternalFiles, ToolsRefuseAFolderAsInput) {
  const std::string dir = fresh_dir("ext_folder_input");
  // pmbuild takes a folder as a batch of inputs (issue 11): an empty one is an error, and no
  // output folder is made for it.
  Spawned build = spawn({PM_PMBUILD, "-q", "-i", dir, "-o", dir + "/out"});
  EXPECT_EQ(build.status, 1);
  EXPECT_EQ(build.output, "pmbuild: no .glb or .gltf file to build in " + dir + "\n");
  EXPECT_FALSE(std::filesystem::exists(dir + "/out"));
  Spawned eval = spawn({PM_PMEVAL, dir, dir});
  EXPECT_EQ(eval.status, 1);
  EXPECT_NE(eval.output.find("pmeval: " + dir + ": is a directory, not a regular file"), std::string::npos) << eval.output;
#ifdef PM_PMVIEW
  Spawned view = spawn({PM_PMVIEW, "--headless", "--frames", "1", dir});
  EXPECT_EQ(view.status, 1);
  EXPECT_EQ(view.output, "pmview: " + dir + ": is a directory, not a regular file\n");
#endif
}

// ---------------------------------------------------------------------------- pmbuild's outputs

TEST(Outputs, ReportEdgeCasesCommitBothOrNothing) {
  const std::string dir = fresh_dir("report_edges");
  const std::string input = dir + "/grid.gltf";
  write_grid(input, 4);
  auto left = [&] {
    std::set<std::string> names;
    for (const std::string& f : folder_entries(dir)) names.insert(f);
    return names;
  };
  // A report path naming a folder (trailing slash or existing): refused before anything is written.
  fs::create_directories(dir + "/existing_dir");
  for (const std::string& report : {dir + "/newdir/", dir + "/existing_dir"}) {
    Spawned run = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/out.glb", "--report", report});
    EXPECT_EQ(run.status, 1) << report;
    EXPECT_NE(run.output.find("is a folder, not a file name for the report"), std::string::npos) << run.output;
    EXPECT_EQ(left(), (std::set<std::string>{"grid.gltf", "existing_dir"})) << report;
    EXPECT_TRUE(fs::is_empty(dir + "/existing_dir"));
  }
  // An unwritable report (its folder does not exist): no output either.
  Spawned missing = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/out.glb", "--report", dir + "/no/such/r.json"});
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.output.find("cannot write report " + dir + "/no/such/r.json"), std::string::npos) << missing.output;
  EXPECT_EQ(left(), (std::set<std::string>{"grid.gltf", "existing_dir"}));
  // The report and the output the same file.
  Spawned same = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/out.glb", "--report", dir + "/out.glb"});
  EXPECT_EQ(same.status, 1) << same.output;
  EXPECT_EQ(left(), (std::set<std::string>{"grid.gltf", "existing_dir"}));
  // Both written.
  Spawned ok = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/out.glb", "--report", dir + "/r.json"});
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_EQ(left(), (std::set<std::string>{"grid.gltf", "existing_dir", "out.glb", "r.json"}));
}

TEST(Outputs, NonUtf8PathsGiveAValidReport) {
  const std::string dir = fresh_dir("utf8");
  const std::string input = dir + "/in\xff.gltf";
  write_grid(input, 4);
  Spawned run = spawn({PM_PMBUILD, "-q", "-i", input, "-o", dir + "/o\xfe.glb", "--report", dir + "/r.json"});
  ASSERT_TRUE(run.exited) << "signal " << run.status << "\n" << run.output;
  ASSERT_EQ(run.status, 0) << run.output;
  std::ifstream in(dir + "/r.json");
  const nlohmann::json report = nlohmann::json::parse(in);  // valid UTF-8, else this throws
  EXPECT_EQ(report["input"].get<std::string>(), dir + "/in\xef\xbf\xbd.gltf");  // U+FFFD
  EXPECT_TRUE(load_container(dir + "/o\xfe.glb"));
}

TEST(Outputs, ContainerListingItsExtensionAsRequiredIsAccepted) {
  // Our own extension in extensionsRequired: our tools read it.
  std::ifstream in(bad_dir() + "/pm_valid.glb", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "\"extensionsUsed\":[\"SKELPM_progressive_mesh\"]";
  const std::string to = "\"extensionsRequired\":[\"SKELPM_progressive_mesh\"]";  // same length as ..Used + 4
  const std::size_t at = bytes.find(from);
  ASSERT_NE(at, std::string::npos);
  std::string with_required = bytes;
  with_required.insert(at + from.size(), "," + to);
  // The JSON chunk grew: re-frame it (pad with spaces to 4 bytes, update both lengths).
  uint32_t json_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  uint32_t grown = json_length + uint32_t(to.size() + 1);
  std::string pad((4 - grown % 4) % 4, ' ');
  with_required.insert(20 + grown, pad);
  grown += uint32_t(pad.size());
  const uint32_t total = uint32_t(with_required.size());
  std::memcpy(with_required.data() + 8, &total, 4);
  std::memcpy(with_required.data() + 12, &grown, 4);
  auto c = load_container_from_memory(with_required.data(), with_required.size(), "required.glb");
  EXPECT_TRUE(c) << c.error().message;
}

// The writer refuses to write what its reader would refuse: a non-finite number (JSON has none;
// tinygltf would write null), or anything else the reader rejects (read back before the rename).
TEST(Outputs, TheWriterWritesOnlyWhatItsReaderTakesBack) {
  auto c = load_container(bad_dir() + "/pm_valid.glb");
  ASSERT_TRUE(c) << c.error().message;
  const std::string dir = fresh_dir("writer_checks");
  BuildResult result;
  result.domains = c->domains;
  result.poses = c->training_poses;
  ASSERT_TRUE(write_container(c->scene, result, dir + "/ok.glb"));
  result.poses.at(1).angle = std::nanf("");
  auto nan_angle = write_container(c->scene, result, dir + "/nan.glb");
  ASSERT_FALSE(nan_angle);
  EXPECT_EQ(nan_angle.error().message, dir + "/nan.glb: training pose angle nan is not finite");
  result.poses = c->training_poses;
  result.domains.at(0).positions.at(4).x = 3e38f;  // finite, but the reader refuses it
  auto huge = write_container(c->scene, result, dir + "/huge.glb");
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().message, dir + "/huge.glb: the written container does not read back (the output: accessor 5 "
                                        "(mesh 0 primitive 0 POSITION): coordinate 3e+38 at element 4 is beyond +-1e18); nothing written");
  EXPECT_EQ(folder_entries(dir), std::vector<std::string>{"ok.glb"});
}

TEST(Outputs, TrainingPosesAreCappedAndTheSummarySaysSo) {
  const std::string dir = fresh_dir("pose_cap");
  write_grid(dir + "/grid.gltf", 4);
  // The grid has no clip: per-joint extremes (6 per joint, 2 joints) + bind = 13 poses; cap 5.
  Spawned run = spawn({PM_PMBUILD, "-i", dir + "/grid.gltf", "-o", dir + "/out.glb", "--extremes", "per-joint",
                       "--max-poses", "5"});
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("= 5 poses) (capped by --max-poses 5 from 13)"), std::string::npos) << run.output;
}

TEST(ResourceLimits, TheBuildIsEstimatedBeforeItAllocates) {
  const std::string dir = fresh_dir("build_budget");
  write_grid(dir + "/grid.gltf", 60);  // 3721 vertices
  // 3721 vertices x 13 poses x 56 B plus 10921 vertices and faces x 700 B is about 10 MB:
  // refused under a 4 MB budget, before building.
  Spawned run = spawn({PM_PMBUILD, "-q", "--memory-budget", "4", "-i", dir + "/grid.gltf", "-o", dir + "/out.glb",
                       "--extremes", "per-joint"});
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("vertices x 13 training poses), over the memory budget of 4 MB"), std::string::npos) << run.output;
  EXPECT_FALSE(fs::exists(dir + "/out.glb"));
  EXPECT_LT(build_memory_estimate(3721, 7200, 13, 2), std::size_t(16) << 20);
  EXPECT_GT(build_memory_estimate(3721, 7200, 13, 2), std::size_t(9) << 20);
}

// SIGINT at several moments of a build (loading, building, near the end): pmbuild dies by the
// signal or finishes; it never leaves a partial output or a temporary file.
TEST(ResourceLimits, InterruptLeavesNoPartialOutput) {
  const std::string dir = temp_path("sigint");
  fs::create_directories(dir);
  const std::string input = dir + "/grid.gltf";
  write_grid(input, 120);  // 28800 triangles
  const std::string output = dir + "/out/model.glb";
  fs::create_directories(dir + "/out");
  // How long an uninterrupted build takes, to spread the interrupts over it.
  const auto start = std::chrono::steady_clock::now();
  Spawned full = spawn({PM_PMBUILD, "-q", "-i", input, "-o", output}, 600);
  const int total_ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count());
  ASSERT_TRUE(full.exited && full.status == 0) << full.output;
  ASSERT_TRUE(fs::exists(output));
  fs::remove(output);
  int killed = 0;
  int fastest_ms = total_ms;  // on a loaded machine the first build can be the slow one
  for (double at : {0.05, 0.3, 0.6, 0.9, 0.97}) {
    const auto begin = std::chrono::steady_clock::now();
    Spawned run = spawn({PM_PMBUILD, "-q", "-i", input, "-o", output}, 600, int(at * fastest_ms));
    if (run.exited)
      fastest_ms = std::min(fastest_ms, int(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                std::chrono::steady_clock::now() - begin).count()));
    std::vector<std::string> left = folder_entries(dir + "/out");
    if (!run.exited) {
      ++killed;
      EXPECT_EQ(run.status, SIGINT) << run.output;
      // Nothing, or (a signal held during the final write is delivered after the rename) the
      // complete output: never a temporary or partial file.
      if (!left.empty()) {
        EXPECT_EQ(left, std::vector<std::string>{"model.glb"}) << "SIGINT at " << at << " of the build";
        EXPECT_TRUE(load_container(output)) << "SIGINT at " << at << " left an output that does not load";
        fs::remove(output);
      }
    } else {
      // Finished before the signal landed (or it landed during the held final write): complete.
      EXPECT_EQ(run.status, 0) << run.output;
      EXPECT_EQ(left, std::vector<std::string>{"model.glb"});
      EXPECT_TRUE(load_container(output)) << "interrupted output does not load";
      fs::remove(output);
    }
  }
  EXPECT_GE(killed, 3) << "the build (" << total_ms << " ms, fastest " << fastest_ms << " ms) finished before most interrupts";
}

// ------------------------------------------------- pmbuild's batch mode: the manifest and folders
// The output folder's manifest and the input folder's entries are untrusted (issue 20): a damaged
// manifest is a warning and a full rebuild, never a failed batch, a crash or a hang; no file
// outside a folder is read or written through a planted symlink; no temporary file is left.

// A batch input folder holding grid.gltf (a tiny skinned grid: quick to build).
std::string batch_input(const std::string& name) {
  const std::string in = fresh_dir(name);
  write_grid(in + "/grid.gltf", 4);
  return in;
}

// pmbuild -i IN -o OUT, killed after 60 s (a FIFO must not hang it).
Spawned batch(const std::string& in, const std::string& out) {
  return spawn({PM_PMBUILD, "-i", in, "-o", out}, 60);
}

std::string manifest_warning(const std::string& out, const std::string& what) {
  return "pmbuild: warning: " + out + "/pmbuild-manifest.json: " + what + "; rebuilding everything\n";
}

// OUT after a batch: exactly `outputs` (each a container that loads), the manifest, and `extra`
// (what the test planted); no temporary file; the manifest a regular file of valid JSON that
// records `recorded` (default: every output).
void expect_complete(const std::string& out, const std::set<std::string>& outputs,
                     const std::set<std::string>& extra = {}, const std::set<std::string>* recorded = nullptr) {
  std::set<std::string> expected = outputs, left;
  expected.insert("pmbuild-manifest.json");
  expected.insert(extra.begin(), extra.end());
  for (const std::string& f : folder_entries(out)) left.insert(f);
  EXPECT_EQ(left, expected) << out;
  for (const std::string& f : left)
    if (!extra.count(f)) {
      EXPECT_EQ(f.find(".tmp"), std::string::npos) << "left behind: " << f;
    }
  for (const std::string& f : outputs) {
    auto c = load_container(out + "/" + f);
    EXPECT_TRUE(c) << f << " is not whole: " << (c ? "" : c.error().message);
  }
  const fs::path manifest = out + "/pmbuild-manifest.json";
  ASSERT_TRUE(fs::is_regular_file(fs::symlink_status(manifest))) << manifest;
  std::ifstream f(manifest);
  const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  ASSERT_TRUE(j.is_object()) << manifest << " is not a JSON object";
  std::set<std::string> names;
  for (const auto& e : j.items()) names.insert(e.key());
  EXPECT_EQ(names, recorded ? *recorded : outputs);
}

class BadManifest : public testing::TestWithParam<Case> {};

TEST_P(BadManifest, IsAWarningAndEveryFileIsRebuilt) {
  const Case& c = GetParam();
  const std::string in = batch_input(std::string("manifest_in_") + c.file), out = fresh_dir(std::string("manifest_out_") + c.file);
  fs::copy_file(bad_dir() + "/" + c.file, out + "/pmbuild-manifest.json");
  const Spawned run = batch(in, out);
  ASSERT_FALSE(run.timed_out) << "pmbuild hung";
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, c.message)), std::string::npos)
      << "expected: " << manifest_warning(out, c.message) << "got: " << run.output;
  EXPECT_NE(run.output.find("1 file(s): 1 built, 0 up to date, 0 failed"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("exception"), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("runtime error"), std::string::npos) << run.output;  // sanitizer builds
  expect_complete(out, {"grid.glb"});
  // The manifest written is sound: the next run skips the file, without a warning.
  const Spawned again = batch(in, out);
  EXPECT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("1 file(s): 0 built, 1 up to date"), std::string::npos) << again.output;
  EXPECT_EQ(again.output.find("warning"), std::string::npos) << again.output;
}

INSTANTIATE_TEST_SUITE_P(Catalogue, BadManifest, testing::ValuesIn(kBadManifest), case_name);

// 200000 nested arrays (400 KB) crashed pmbuild: the manifest's writer recursed.
TEST(BatchInput, AManifestNestedDeeperThanTheStackIsAWarning) {
  const std::string in = batch_input("manifest_deep_in"), out = fresh_dir("manifest_deep_out");
  std::ofstream(out + "/pmbuild-manifest.json") << "{\"old.glb\":{\"extras\":" << std::string(200000, '[')
                                                << std::string(200000, ']') << "}}";
  const Spawned run = batch(in, out);
  ASSERT_FALSE(run.timed_out) << "pmbuild hung";
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, "JSON nests arrays/objects deeper than 128 levels")), std::string::npos)
      << run.output;
  expect_complete(out, {"grid.glb"});
  EXPECT_LT(fs::file_size(out + "/pmbuild-manifest.json"), 1000u);
}

// A manifest over the size cap (a sparse file: costs no disk) is not read.
TEST(BatchInput, AHugeManifestIsNotRead) {
  const std::string in = batch_input("manifest_huge_in"), out = fresh_dir("manifest_huge_out");
  { std::ofstream(out + "/pmbuild-manifest.json") << "{}"; }
  fs::resize_file(out + "/pmbuild-manifest.json", (std::uint64_t(64) << 20) + 1);
  const Spawned run = batch(in, out);
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, "file size 67108865 is over the memory budget (67108864 bytes)")),
            std::string::npos) << run.output;
  expect_complete(out, {"grid.glb"});
}

// Opening a FIFO for reading blocks until a writer comes: the manifest is checked first.
TEST(BatchInput, AManifestThatIsAFifoIsNotRead) {
  const std::string in = batch_input("manifest_fifo_in"), out = fresh_dir("manifest_fifo_out");
  ASSERT_EQ(mkfifo((out + "/pmbuild-manifest.json").c_str(), 0600), 0);
  const Spawned run = batch(in, out);
  ASSERT_FALSE(run.timed_out) << "pmbuild blocked on the FIFO";
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, "is a FIFO (named pipe), not a regular file")), std::string::npos)
      << run.output;
  expect_complete(out, {"grid.glb"});  // the FIFO replaced by the manifest
}

// A folder where the manifest goes: warned about, left alone (the manifest cannot be written).
TEST(BatchInput, AManifestThatIsAFolderIsNotRead) {
  const std::string in = batch_input("manifest_dir_in"), out = fresh_dir("manifest_dir_out");
  fs::create_directories(out + "/pmbuild-manifest.json/inside");
  const Spawned run = batch(in, out);
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, "is a directory, not a regular file")), std::string::npos) << run.output;
  EXPECT_EQ(run.output.find("basic_filebuf"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("pmbuild: cannot write " + out + "/pmbuild-manifest.json ("), std::string::npos) << run.output;
  std::set<std::string> left;
  for (const std::string& f : folder_entries(out)) left.insert(f);
  EXPECT_EQ(left, (std::set<std::string>{"grid.glb", "pmbuild-manifest.json"}));
  EXPECT_TRUE(fs::is_directory(out + "/pmbuild-manifest.json/inside"));
  EXPECT_TRUE(load_container(out + "/grid.glb"));
}

// A manifest that is a symlink out of the output folder is not read (here it would say the
// output is up to date), and the link, not its target, is replaced; one inside the folder is read.
TEST(BatchInput, AManifestSymlinkLeavingTheOutputFolderIsNotRead) {
  const std::string root = fresh_dir("manifest_link");
  const std::string in = batch_input("manifest_link/in"), out = root + "/out";
  ASSERT_EQ(batch(in, out).status, 0);
  fs::rename(out + "/pmbuild-manifest.json", root + "/outside.json");
  std::ifstream f(root + "/outside.json");
  const std::string outside((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  fs::create_symlink("../outside.json", out + "/pmbuild-manifest.json");
  const Spawned run = batch(in, out);
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find(manifest_warning(out, "is a symlink leading outside the folder " + fs::canonical(out).string())),
            std::string::npos) << run.output;
  EXPECT_NE(run.output.find("1 file(s): 1 built, 0 up to date"), std::string::npos) << run.output;
  expect_complete(out, {"grid.glb"});
  std::ifstream g(root + "/outside.json");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(g)), std::istreambuf_iterator<char>()), outside);

  fs::rename(out + "/pmbuild-manifest.json", out + "/kept.json");
  fs::create_symlink("kept.json", out + "/pmbuild-manifest.json");
  const Spawned inside = batch(in, out);
  EXPECT_EQ(inside.status, 0) << inside.output;
  EXPECT_EQ(inside.output.find("warning"), std::string::npos) << inside.output;
  EXPECT_NE(inside.output.find("1 file(s): 0 built, 1 up to date"), std::string::npos) << inside.output;
  expect_complete(out, {"grid.glb"}, {"kept.json"});
}

// pmbuild-manifest.json.tmp planted as a symlink to a file outside, or as a FIFO: the manifest
// goes to a fresh temporary file instead (O_EXCL), the planted one is neither written nor opened.
TEST(BatchInput, APlantedTemporaryManifestIsNotWrittenThrough) {
  const std::string root = fresh_dir("manifest_tmp");
  const std::string in = batch_input("manifest_tmp/in"), out = root + "/out";
  fs::create_directories(out);
  std::ofstream(root + "/victim.txt") << "precious";
  fs::create_symlink("../victim.txt", out + "/pmbuild-manifest.json.tmp");
  for (int run = 0; run < 3; ++run) {  // (a fixed name was written through in 2 of 3 runs)
    const Spawned r = spawn({PM_PMBUILD, "--force", "-i", in, "-o", out}, 60);
    ASSERT_TRUE(r.exited) << "pmbuild died by signal " << r.status << "\n" << r.output;
    EXPECT_EQ(r.status, 0) << r.output;
    std::ifstream v(root + "/victim.txt");
    EXPECT_EQ(std::string((std::istreambuf_iterator<char>(v)), std::istreambuf_iterator<char>()), "precious");
    EXPECT_TRUE(fs::is_symlink(out + "/pmbuild-manifest.json.tmp"));
    expect_complete(out, {"grid.glb"}, {"pmbuild-manifest.json.tmp"});
  }
  fs::remove(out + "/pmbuild-manifest.json.tmp");
  ASSERT_EQ(mkfifo((out + "/pmbuild-manifest.json.tmp").c_str(), 0600), 0);
  const Spawned fifo = spawn({PM_PMBUILD, "--force", "-i", in, "-o", out}, 60);
  ASSERT_FALSE(fifo.timed_out) << "pmbuild blocked on the planted FIFO";
  ASSERT_TRUE(fifo.exited) << "pmbuild died by signal " << fifo.status << "\n" << fifo.output;
  EXPECT_EQ(fifo.status, 0) << fifo.output;
  expect_complete(out, {"grid.glb"}, {"pmbuild-manifest.json.tmp"});
}

// An uploaded folder: only its regular files are built; a symlink is followed only when its real
// path stays inside the folder; what is skipped is named in a warning; FIFOs do not block.
TEST(BatchInput, AFolderEntryLeadingOutsideOrNotAFileIsSkipped) {
  const std::string root = fresh_dir("batch_folder");
  const std::string in = batch_input("batch_folder/in"), out = root + "/out";
  write_grid(root + "/secret.gltf", 4);
  fs::create_directories(root + "/models");
  write_grid(root + "/models/other.gltf", 4);
  fs::create_symlink("grid.gltf", in + "/link_in.gltf");
  fs::create_symlink("../secret.gltf", in + "/link_out.gltf");
  fs::create_symlink(root + "/secret.gltf", in + "/link_absolute.glb");
  fs::create_symlink("../models", in + "/folder_out.glb");
  fs::create_symlink("missing.glb", in + "/dangling.glb");
  ASSERT_EQ(mkfifo((in + "/pipe.glb").c_str(), 0600), 0);
  fs::create_directories(in + "/folder.glb");
  const Spawned run = batch(in, out);
  ASSERT_FALSE(run.timed_out) << "pmbuild blocked on the FIFO";
  ASSERT_TRUE(run.exited) << "pmbuild died by signal " << run.status << "\n" << run.output;
  EXPECT_EQ(run.status, 0) << run.output;
  const std::string real_in = fs::canonical(in).string();
  for (const std::string& line : {
           "pmbuild: warning: " + in + "/link_out.gltf: is a symlink leading outside the folder " + real_in + "; skipped\n",
           "pmbuild: warning: " + in + "/link_absolute.glb: is a symlink leading outside the folder " + real_in + "; skipped\n",
           "pmbuild: warning: " + in + "/folder_out.glb: is a symlink leading outside the folder " + real_in + "; skipped\n",
           "pmbuild: warning: " + in + "/dangling.glb: is a symlink that cannot be resolved (No such file or directory); skipped\n",
           "pmbuild: warning: " + in + "/pipe.glb: is a FIFO (named pipe), not a regular file; skipped\n",
           "pmbuild: warning: " + in + "/folder.glb: is a directory, not a regular file; skipped\n"})
    EXPECT_NE(run.output.find(line), std::string::npos) << "expected: " << line << "got: " << run.output;
  EXPECT_NE(run.output.find("2 file(s): 2 built, 0 up to date, 0 failed"), std::string::npos) << run.output;
  expect_complete(out, {"grid.glb", "link_in.glb"});
}

// A file name that is not UTF-8 (JSON cannot hold it) is built, not recorded, and said so; the
// batch and its manifest carry on (nlohmann's type_error.316 ended it, leaving the .tmp).
TEST(BatchInput, ANonUtf8NameIsBuiltButNotRecorded) {
  const std::string in = batch_input("batch_utf8_in"), out = fresh_dir("batch_utf8_out");
  write_grid(in + "/odd\xff.gltf", 4);
  for (int run = 0; run < 2; ++run) {
    const Spawned r = batch(in, out);
    ASSERT_TRUE(r.exited) << "pmbuild died by signal " << r.status << "\n" << r.output;
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("pmbuild: warning: " + in + "/odd\xff.gltf: its path is not UTF-8, so the manifest cannot "
                            "record it (it is rebuilt on every run)\n"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("exception"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(run == 0 ? "2 file(s): 2 built, 0 up to date" : "2 file(s): 1 built, 1 up to date"),
              std::string::npos) << r.output;
    const std::set<std::string> recorded = {"grid.glb"};
    expect_complete(out, {"grid.glb", "odd\xff.glb"}, {}, &recorded);
  }
}

}  // namespace
}  // namespace pm::test
