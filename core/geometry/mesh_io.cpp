#include "core/geometry/mesh_io.hpp"

// OpenMesh's vectors are deliberately left uninitialised by their default constructor, which
// GCC reports (as maybe-uninitialized) where OpenMesh's property arrays grow.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <utility>

#include "core/geometry/glb.hpp"
#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<>;
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<>;

// OpenMesh reads and writes through one shared object per format, each keeping the file at
// hand in members (the OBJ reader's folder, the PLY reader's elements), so two threads in
// OpenMesh's IO at once corrupt each other: dataset preparation reads meshes from several.
std::mutex& openmesh_io_mutex() {
  static std::mutex mutex;
  return mutex;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Every vertex and face takes at least a byte of the file, and no mesh rayonet reads comes near
// kMaxElements (2^28, over 3 GB of vertices).
void check_declared_counts(const std::string& where, std::uintmax_t file_bytes, std::uintmax_t n_vertices,
                           std::uintmax_t n_faces, std::uintmax_t n_edges) {
  constexpr std::uintmax_t kMaxElements = std::uintmax_t{1} << 28;
  const std::uintmax_t limit = std::min(file_bytes, kMaxElements);
  if (n_vertices > limit || n_faces > limit || n_edges > 3 * limit)
    throw Error(where + ": the header declares " + std::to_string(n_vertices) + " vertices and " +
                std::to_string(n_faces) + " faces, more than " +
                (limit == file_bytes ? "its " + std::to_string(file_bytes) + " bytes can hold"
                                     : std::to_string(kMaxElements) + ", the most rayonet reads"));
}

// OpenMesh's importer silently drops faces with invalid indices and moves non-manifold ones
// onto copies of their vertices; this one also records every face as the file gives it (in
// file vertex numbers), so that read_mesh can reject bad indices and keep the connectivity.
// It also checks the counts an OFF or PLY header declares before OpenMesh reserves memory for
// them.
class RecordingImporter : public OpenMesh::IO::ImporterT<PolyMesh> {
 public:
  RecordingImporter(PolyMesh& mesh, std::string where, std::uintmax_t file_bytes)
      : ImporterT(mesh), where_(std::move(where)), file_bytes_(file_bytes) {}
  using ImporterT::add_face;
  using ImporterT::add_vertex;

  void reserve(unsigned int n_vertices, unsigned int n_edges, unsigned int n_faces) override {
    check_declared_counts(where_, file_bytes_, n_vertices, n_faces, n_edges);
    ImporterT::reserve(n_vertices, n_edges, n_faces);
  }

  OpenMesh::VertexHandle add_vertex(const OpenMesh::Vec3f& p) override { return record(ImporterT::add_vertex(p)); }
  OpenMesh::VertexHandle add_vertex(const OpenMesh::Vec3d& p) override { return record(ImporterT::add_vertex(p)); }
  OpenMesh::VertexHandle add_vertex() override { return record(ImporterT::add_vertex()); }

  OpenMesh::FaceHandle add_face(const VHandles& handles) override {
    std::vector<int>& face = faces.emplace_back();
    for (const OpenMesh::VertexHandle& h : handles) {
      const bool known = h.idx() >= 0 && static_cast<std::size_t>(h.idx()) < file_index.size() &&
                         file_index[static_cast<std::size_t>(h.idx())] >= 0;
      if (!known) {
        bad_index = h.idx();
        return OpenMesh::FaceHandle();
      }
      face.push_back(file_index[static_cast<std::size_t>(h.idx())]);
    }
    // OpenMesh builds its face too: readers set attributes on the handle it returns.
    return ImporterT::add_face(handles);
  }

  std::vector<OpenMesh::VertexHandle> file_vertices;  // in file order
  std::vector<int> file_index;                        // by handle: index in file_vertices, or -1
  std::vector<std::vector<int>> faces;
  std::optional<int> bad_index;

 private:
  std::string where_;
  std::uintmax_t file_bytes_;

  OpenMesh::VertexHandle record(OpenMesh::VertexHandle h) {
    // Copies OpenMesh made for non-manifold faces sit between file vertices: map them to -1.
    file_index.resize(static_cast<std::size_t>(h.idx()) + 1, -1);
    file_index.back() = static_cast<int>(file_vertices.size());
    file_vertices.push_back(h);
    return h;
  }
};

double triangle_area(const TriangleMesh& m, const Eigen::Vector3i& f) {
  const Eigen::Vector3d a = m.vertices[static_cast<std::size_t>(f[0])].cast<double>();
  const Eigen::Vector3d b = m.vertices[static_cast<std::size_t>(f[1])].cast<double>();
  const Eigen::Vector3d c = m.vertices[static_cast<std::size_t>(f[2])].cast<double>();
  return 0.5 * (b - a).cross(c - a).norm();
}

bool is_ply_type(const std::string& type) {
  static const std::set<std::string> kTypes = {"char",  "uchar", "short", "ushort",  "int",     "uint",
                                               "float", "double", "int8", "uint8",   "int16",   "uint16",
                                               "int32", "uint32", "float32", "float64"};
  return kTypes.count(type) != 0;
}

// OpenMesh 9.0's PLY reader reads its header word by word until one is "end_header", and goes
// on forever when a read fails first (the file ends, a count is not a number); with an unknown
// type or a wide list count it reads faces of billions of indices; a property before any
// element line writes through an empty element list; the words after an unknown keyword
// (obj_info) are read as keywords. read_mesh lets through only headers of the grammar this
// checks: lists counted in 8 bits, properties after an element, obj_info lines without
// header keywords (all found by fuzz_mesh).
void check_ply_header(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  int number = 0;
  bool element_seen = false;
  for (std::string line; std::getline(in, line);) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    if (number == 1) {
      if (w != std::vector<std::string>{"ply"}) break;
      continue;
    }
    if (w.size() == 1 && w[0] == "end_header") return;
    if (!w.empty() && w[0] == "comment") continue;  // OpenMesh skips the rest of the line
    const bool keyword_free = std::none_of(w.begin(), w.end(), [](const std::string& word) {
      return word == "element" || word == "property" || word == "end_header";
    });
    if (!w.empty() && w[0] == "obj_info" && keyword_free) continue;
    const bool count = w.size() == 3 && !w[2].empty() && w[2].size() <= 10 &&
                       std::all_of(w[2].begin(), w[2].end(), [](char c) { return c >= '0' && c <= '9'; }) &&
                       std::stoull(w[2]) <= 0xffffffffull;  // OpenMesh reads it as an unsigned int
    const bool known = !w.empty() && ((w.size() == 3 && w[0] == "format" && w[2] == "1.0" &&
                        (w[1] == "ascii" || w[1] == "binary_little_endian" || w[1] == "binary_big_endian")) ||
                       (w[0] == "element" && count) ||
                       (w[0] == "property" && element_seen && w.size() == 3 && is_ply_type(w[1])) ||
                       (w[0] == "property" && element_seen && w.size() == 5 && w[1] == "list" &&
                        (w[2] == "uchar" || w[2] == "uint8" || w[2] == "char" || w[2] == "int8") && is_ply_type(w[3])));
    if (!known)
      throw Error(where + ": PLY header line " + std::to_string(number) +
                  " is not a format, element, property (of a PLY type, after an element; lists counted in 8 bits), "
                  "comment or obj_info line");
    element_seen = element_seen || w[0] == "element";
  }
  throw Error(where + ": not a PLY file with an end_header line");
}

// OpenMesh 9.0's OBJ reader aborts (an assertion) on a face corner without its vertex number,
// e.g. "f /1 2 3"; read_mesh checks that every corner starts with one (found by fuzz_mesh).
void check_obj_faces(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    std::istringstream words(line);
    std::string word;
    if (!(words >> word) || word != "f") continue;
    while (words >> word) {
      const std::size_t digit = word[0] == '-' ? 1 : 0;
      if (digit >= word.size() || word[digit] < '0' || word[digit] > '9')
        throw Error(where + ": a face corner on line " + std::to_string(number) + " does not start with a vertex number");
    }
  }
}

// A number as istream reads it into a float: OpenMesh's OFF reader stops parsing at the first
// token that is not (or that overflows a float) and then reads stale counts for every face.
bool is_off_number(const std::string& word) {
  const auto digits_from = [&word](std::size_t& i) {
    const std::size_t start = i;
    while (i < word.size() && word[i] >= '0' && word[i] <= '9') ++i;
    return i - start;
  };
  std::size_t i = !word.empty() && (word[0] == '+' || word[0] == '-') ? 1 : 0;
  std::size_t digits = digits_from(i);
  if (i < word.size() && word[i] == '.') digits += digits_from(++i);
  if (digits == 0) return false;
  if (i < word.size() && (word[i] == 'e' || word[i] == 'E')) {
    if (++i < word.size() && (word[i] == '+' || word[i] == '-')) ++i;
    if (digits_from(i) == 0) return false;
  }
  if (i != word.size()) return false;
  errno = 0;
  const float value = std::strtof(word.c_str(), nullptr);
  return errno != ERANGE && std::isfinite(value);
}

bool is_decimal(const std::string& word, std::size_t max_digits) {
  return !word.empty() && word.size() <= max_digits &&
         std::all_of(word.begin(), word.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool is_off_count(const std::string& word) {
  return is_decimal(word, 10) && std::stoull(word) <= 0xffffffffull;  // OpenMesh reads it as an unsigned int
}

// Header counts may be larger (check_declared_counts names them), up to what stoull holds.
bool is_off_header_count(const std::string& word) { return is_decimal(word, 19); }

// OpenMesh 9.0's OFF reader takes each face's vertex count as an unsigned int and reads that
// many indices even past the end of the file, so a count that reads as huge ("3-3") or a
// file that ends early makes it push indices until memory or time runs out (found by
// fuzz_mesh). read_mesh lets through only ASCII OFF files of this grammar: a [ST][C][N]OFF
// line, a line of the three counts, one line per vertex starting with 3 numbers (6 with N),
// and one line per face of a count n >= 3 and n vertex numbers (then colour values with C).
void check_off_records(const std::string& path, const std::string& where, std::uintmax_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  static const std::regex kHeader(R"((ST)?(C)?(N)?OFF\s*)");
  std::smatch header;
  if (!std::regex_match(line, header, kHeader))
    throw Error(where + ": the first line is not an ASCII OFF header ([ST][C][N]OFF; binary OFF is not read)");
  const bool colours = header[2].matched;
  const std::size_t vertex_numbers = header[3].matched ? 6 : 3;

  int number = 1;
  std::vector<std::string> w;
  const auto next_record = [&]() {  // the next line with words on it
    while (std::getline(in, line)) {
      ++number;
      w.clear();
      for (std::size_t end = 0;;) {  // split at whitespace, as istream's >> does
        const std::size_t start = line.find_first_not_of(" \t\r\n\v\f", end);
        if (start == std::string::npos) break;
        end = line.find_first_of(" \t\r\n\v\f", start);
        w.push_back(line.substr(start, end == std::string::npos ? std::string::npos : end - start));
      }
      if (!w.empty()) return true;
    }
    return false;
  };
  const auto at_line = [&]() { return " (line " + std::to_string(number) + ")"; };

  if (!next_record() || w.size() != 3 || !std::all_of(w.begin(), w.end(), is_off_header_count))
    throw Error(where + ": the line after the header is not three counts (vertices, faces, edges)" + at_line());
  const std::uintmax_t n_vertices = std::stoull(w[0]), n_faces = std::stoull(w[1]);
  check_declared_counts(where, file_bytes, n_vertices, n_faces, std::stoull(w[2]));
  for (std::uintmax_t v = 0; v < n_vertices; ++v)
    if (!next_record() || w.size() < vertex_numbers || !std::all_of(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(vertex_numbers), is_off_number))
      throw Error(where + ": vertex " + std::to_string(v) + " of " + std::to_string(n_vertices) + " is not a line of " +
                  std::to_string(vertex_numbers) + " numbers" + at_line());
  for (std::uintmax_t f = 0; f < n_faces; ++f) {
    const bool counted = next_record() && is_off_count(w[0]);
    const std::uintmax_t corners = counted ? std::stoull(w[0]) : 0;
    const bool complete = corners >= 3 && w.size() >= 1 + corners && (colours || w.size() == 1 + corners) &&
                          std::all_of(w.begin() + 1, w.begin() + 1 + static_cast<std::ptrdiff_t>(corners), is_off_count);
    if (!complete)
      throw Error(where + ": face " + std::to_string(f) + " of " + std::to_string(n_faces) +
                  " is not a line of a count n >= 3 and n vertex numbers" + (colours ? " (then its colour)" : "") +
                  at_line());
  }
}

void check_indices(const std::string& where, const TriangleMesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[i][k] < 0 || mesh.faces[i][k] >= n)
        throw Error(where + ": face " + std::to_string(i) + " indexes vertex " + std::to_string(mesh.faces[i][k]) +
                    " of " + std::to_string(n));
}

}  // namespace

TriangleMesh read_mesh(const std::string& path) {
  const std::string where = "read_mesh: " + path;
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl")
    throw Error(where + ": unsupported format '" + ext + "' (need .obj, .off, .ply or .stl)");
  if (!std::filesystem::is_regular_file(path)) throw Error(where + ": no such file");
  std::error_code size_error;
  const std::uintmax_t file_bytes = std::filesystem::file_size(path, size_error);
  if (size_error) throw Error(where + ": cannot read its size: " + size_error.message());
  if (ext == ".ply") check_ply_header(path, where);
  if (ext == ".obj") check_obj_faces(path, where);
  if (ext == ".off") check_off_records(path, where, file_bytes);

  PolyMesh poly;
  RecordingImporter importer(poly, where, file_bytes);
  OpenMesh::IO::Options options;
  {
    const std::lock_guard<std::mutex> lock(openmesh_io_mutex());
    if (!OpenMesh::IO::IOManager().read(path, importer, options))
      throw Error(where + ": OpenMesh could not read or parse it");
  }
  if (importer.bad_index)
    throw Error(where + ": a face indexes vertex " + std::to_string(*importer.bad_index) + " of " +
                std::to_string(importer.file_vertices.size()) + " (out of range)");

  TriangleMesh mesh;
  mesh.vertices.reserve(importer.file_vertices.size());
  for (const OpenMesh::VertexHandle& h : importer.file_vertices) {
    const PolyMesh::Point& p = poly.point(h);
    const Eigen::Vector3f v(p[0], p[1], p[2]);
    if (!v.allFinite())
      throw Error(where + ": vertex " + std::to_string(mesh.vertices.size()) + " is not finite");
    mesh.vertices.push_back(v);
  }
  for (const std::vector<int>& face : importer.faces) {
    const std::size_t n = face.size();
    const bool repeats = std::set<int>(face.begin(), face.end()).size() != n;
    if (n < 3 || repeats) continue;
    for (std::size_t k = 1; k + 1 < n; ++k) mesh.faces.emplace_back(face[0], face[k], face[k + 1]);
  }
  if (mesh.faces.empty()) throw Error(where + ": no faces");
  const bool any_area = std::any_of(mesh.faces.begin(), mesh.faces.end(),
                                    [&](const Eigen::Vector3i& f) { return triangle_area(mesh, f) > 0; });
  if (!any_area) throw Error(where + ": every face is degenerate (zero area)");
  return mesh;
}

void write_mesh(const std::string& path, const TriangleMesh& mesh) {
  const std::string where = "write_mesh: " + path;
  const std::string ext = lower_extension(path);
  if (ext == ".glb") {
    const std::string bytes = encode_glb(mesh, where);
    write_file_atomically(path,
                          [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
    return;
  }
  OpenMesh::IO::Options options;
  if (ext == ".ply")
    options = OpenMesh::IO::Options(OpenMesh::IO::Options::Binary | OpenMesh::IO::Options::LSB);
  else if (ext != ".obj" && ext != ".off")
    throw Error(where + ": unsupported format '" + ext + "' (need .obj, .off, .ply or .glb)");
  check_indices(where, mesh);

  TriMesh tri;
  std::vector<OpenMesh::VertexHandle> handles;
  handles.reserve(mesh.vertices.size());
  for (const Eigen::Vector3f& v : mesh.vertices) handles.push_back(tri.add_vertex(TriMesh::Point(v.x(), v.y(), v.z())));
  for (const Eigen::Vector3i& f : mesh.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;  // OpenMesh cannot store these
    const OpenMesh::VertexHandle a = handles[static_cast<std::size_t>(f[0])], b = handles[static_cast<std::size_t>(f[1])],
                                 c = handles[static_cast<std::size_t>(f[2])];
    if (tri.add_face(a, b, c).is_valid()) continue;
    // Non-manifold here: give the triangle its own vertices (what OpenMesh's importer does).
    tri.add_face(tri.add_vertex(tri.point(a)), tri.add_vertex(tri.point(b)), tri.add_vertex(tri.point(c)));
  }
  // OpenMesh's writers log "[OBJWriter] : write file" and the like to stdout through omlog();
  // our tools print their own results there. Its errors (omerr) stay on.
  static const bool quiet = (omlog().disable(), true);
  (void)quiet;
  write_file_atomically(path, [&](std::ostream& out) {
    const std::lock_guard<std::mutex> lock(openmesh_io_mutex());
    if (!OpenMesh::IO::write_mesh(tri, out, ext, options, 9)) throw Error(where + ": OpenMesh could not write it");
  });
}

Normalization normalize_mesh(TriangleMesh& mesh) {
  if (mesh.vertices.empty()) throw Error("normalize_mesh: the mesh has no vertices");
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& v : mesh.vertices) box.extend(v);
  Normalization n;
  n.loc = box.center();
  n.scale = box.sizes().maxCoeff();
  if (!(n.scale > 0) || !std::isfinite(n.scale))
    throw Error("normalize_mesh: the bounding box has size " + std::to_string(n.scale));
  for (Eigen::Vector3f& v : mesh.vertices) v = (v - n.loc) / n.scale;
  return n;
}

}  // namespace rayonet
