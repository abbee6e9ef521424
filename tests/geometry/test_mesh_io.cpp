#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "core/geometry/mesh_io.hpp"
#include "runtime/error.hpp"
#include "tests/geometry/shapes.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class MeshIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-mesh-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }

  // Faces rotated to start at their smallest index: writers may start a face anywhere.
  static std::vector<Eigen::Vector3i> canonical(const std::vector<Eigen::Vector3i>& faces) {
    std::vector<Eigen::Vector3i> out;
    for (Eigen::Vector3i f : faces) {
      while (f[0] != f.minCoeff()) f = Eigen::Vector3i(f[1], f[2], f[0]);
      out.push_back(f);
    }
    return out;
  }

  // read_mesh throws an Error whose message names the file and contains `what`.
  static void expect_error(const std::string& file, const std::string& what) {
    try {
      read_mesh(file);
      ADD_FAILURE() << "no error for " << file;
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(file), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
  }

  fs::path dir_;
};

TEST_F(MeshIoTest, RoundTripsThroughEveryWritableFormat) {
  for (const TriangleMesh& mesh : {testing::make_cube(0.4f), testing::make_icosphere(2, 0.7f)})
    for (const std::string ext : {".obj", ".ply", ".off", ".OBJ"}) {
      const std::string file = path("m" + ext);
      write_mesh(file, mesh);
      const TriangleMesh back = read_mesh(file);
      EXPECT_EQ(back.vertices, mesh.vertices) << ext;  // 9 digits: floats come back exactly
      EXPECT_EQ(canonical(back.faces), canonical(mesh.faces)) << ext;
    }
}

// OpenMesh's readers and writers are shared objects with per-file state (the OBJ reader's
// folder, the PLY reader's element list): the dataset preparation reads and writes meshes from
// several threads at once, which must give what one thread gives.
TEST_F(MeshIoTest, ThreadsReadingAndWritingAtOnceGetWhatOneThreadGets) {
  const TriangleMesh sphere = testing::make_icosphere(2, 0.7f);
  const std::vector<std::string> exts = {".obj", ".ply", ".off"};
  constexpr int kThreads = 6, kRounds = 40;
  std::vector<std::string> failures(kThreads);
  std::vector<std::thread> pool;
  for (int t = 0; t < kThreads; ++t)
    pool.emplace_back([&, t] {
      try {
        for (int round = 0; round < kRounds; ++round) {
          const std::string file = path("t" + std::to_string(t) + "-" + std::to_string(round) + exts[(t + round) % 3]);
          write_mesh(file, sphere);
          const TriangleMesh back = read_mesh(file);
          if (back.vertices != sphere.vertices || canonical(back.faces) != canonical(sphere.faces))
            throw Error(file + " came back different");
        }
      } catch (const std::exception& e) {
        failures[static_cast<std::size_t>(t)] = e.what();
      }
    });
  for (std::thread& th : pool) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[static_cast<std::size_t>(t)], "") << "thread " << t;
}

TEST_F(MeshIoTest, ReadsAsciiStlWithMergedVertices) {
  const TriangleMesh cube = testing::make_cube();
  std::string stl = "solid cube\n";
  for (const Eigen::Vector3i& f : cube.faces) {
    stl += "facet normal 0 0 0\nouter loop\n";
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& v = cube.vertices[static_cast<std::size_t>(f[k])];
      stl += "vertex " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) + "\n";
    }
    stl += "endloop\nendfacet\n";
  }
  stl += "endsolid cube\n";
  const TriangleMesh m = read_mesh(write_text("cube.stl", stl));
  EXPECT_EQ(m.faces.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
}

TEST_F(MeshIoTest, TriangulatesPolygons) {
  const TriangleMesh obj = read_mesh(write_text("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nf 1 2 3 5 4\n"));
  ASSERT_EQ(obj.faces.size(), 3u);
  EXPECT_EQ(obj.faces[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(obj.faces[2], Eigen::Vector3i(0, 4, 3));
  const TriangleMesh off = read_mesh(write_text("quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"));
  EXPECT_EQ(off.faces.size(), 2u);
}

TEST_F(MeshIoTest, BadFilesGiveErrorsNamingTheFile) {
  expect_error(path("missing.obj"), "no such file");
  expect_error(write_text("empty.obj", ""), "no faces");
  expect_error(write_text("points.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"), "no faces");
  expect_error(write_text("garbage.ply", "this is not a ply file\n"), "not a PLY file");
  // OpenMesh's text readers do not parse "nan" or "inf": the OBJ reader skips the vertex line
  // (the face then misses its vertex); read_mesh refuses such an OFF vertex before OpenMesh.
  expect_error(write_text("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"), "out of range");
  expect_error(write_text("inf.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 inf 0\n3 0 1 2\n"),
               "vertex 2 of 3 is not a line of 3 numbers (line 5)");
  expect_error(write_text("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"), "out of range");
  expect_error(write_text("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n"), "out of range");
  expect_error(write_text("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n"), "degenerate");
  expect_error(write_text("mesh.xyz", "1 2 3\n"), "unsupported");
}

// Counts an OFF or PLY header declares are checked before OpenMesh reserves memory for them
// (2^40 faces, 4e9 vertices, or merely more elements than the file has bytes).
TEST_F(MeshIoTest, DeclaredCountsAreCheckedBeforeAllocating) {
  expect_error(write_text("faces_2_40.off", "OFF\n3 1099511627776 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
               "the header declares");
  expect_error(write_text("faces_past_the_file.off", "OFF\n3 100000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
               "3 vertices and 100000 faces, more than its 41 bytes can hold");
  const std::string ply_header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_error(write_text("vertices_4e9.ply", ply_header), "4000000000 vertices and 1 faces, more than its");
}

// Inputs fuzz_mesh found on which OpenMesh 9.0's PLY reader never returned (its header loop
// runs on once a read fails: a header that ends before end_header, a vertex count mangled into
// "vert\t\0\0\0ex 3") or ran out of memory (an unknown list type). read_mesh refuses them
// before OpenMesh sees them.
TEST_F(MeshIoTest, PlyHeadersThatHangOpenMeshAreRefused) {
  expect_error(write_text("no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"),
               "not a PLY file with an end_header line");
  const std::string mangled_count =
      std::string("ply\nformat ascii 1.0\nelement vert\t\0\0\0ex 3\n", 38) +
      "property float x\nproperty float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expect_error(write_text("mangled_count.ply", mangled_count),
               "PLY header line 3 is not a format, element, property");
  // An index type OpenMesh does not know ("int\xff\xff\xff\xff\xff"): it read billions of indices.
  const std::string unknown_type =
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int\xff\xff\xff\xff\xff vertex_indices\nend_header\n"
      "0 0 0\n1 0at x\npr0\n3 0 1 2\n";
  expect_error(write_text("unknown_type.ply", unknown_type), "PLY header line 8 is not a format, element, property");
}

// fuzz_mesh's inputs on which OpenMesh 9.0's PLY reader wrote through an empty element list
// (SEGV): a property line before any element line, here because the vertex element line was
// cut into a comment ("comment ve\0...\1rtex 4"), and the same reached through obj_info, whose
// words OpenMesh reads as header keywords.
TEST_F(MeshIoTest, PlyPropertiesBeforeAnElementAreRefused) {
  const std::string cut_element =
      std::string("ply\nformat binary_little_endian 1.0\ncomment ve\0\0\0\0\0\0\0\1rtex 4\n", 61) +
      "property float x\nproperty float y\nproperty float z\nelement face 3\n"
      "property list uchar int vertex_indices\nend_header\n" + std::string(74, '\0');
  expect_error(write_text("cut_element.ply", cut_element),
               "PLY header line 4 is not a format, element, property (of a PLY type, after an element;");
  expect_error(write_text("obj_info.ply", "ply\nformat ascii 1.0\nobj_info property float x\nelement vertex 3\n"
                                          "property float x\nproperty float y\nproperty float z\nend_header\n"),
               "PLY header line 3 is not");
  // obj_info without header keywords stays readable.
  const TriangleMesh info = read_mesh(write_text(
      "info.ply", "ply\nformat ascii 1.0\nobj_info made by hand\nelement vertex 3\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"));
  EXPECT_EQ(info.faces.size(), 1u);
}

// fuzz_mesh's input on which OpenMesh 9.0's OBJ reader aborted (assertion !vhandles.empty()): a
// face corner "\t/1v" with no vertex number; the same in its shortest form, "f /1".
TEST_F(MeshIoTest, ObjFaceCornersWithoutAVertexAreRefused) {
  expect_error(write_text("fuzz_found.obj", std::string(" 0 0 1\nf \0\t/1v \x86\x86\x86" "0 2//1 3/d\0\xcc\n", 31)),
               "does not start with a vertex number");
  expect_error(write_text("slash.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n"), "a face corner on line 4 does not start");
}

// fuzz_mesh's input on which OpenMesh 9.0's OFF reader ran out of memory: the face record
// "3 0 3-3 ..." gives a later face a count of about 4e9 (-3 read as unsigned), and OpenMesh
// reads that many indices past the end of the file. The same flaw in shorter forms: a count
// that no line holds, a file that ends before its last face, a vertex that is not numbers
// (after which OpenMesh reads every face with the vertex count as its corner count).
TEST_F(MeshIoTest, OffRecordsThatOverrunOpenMeshAreRefused) {
  const std::string fuzz_found =
      "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3\n3 0 3-3 0 30 0\n1 0 0\n0 1 3 0 2 1\n"
      "3 0 1 3\n3 0 4 2\n3 1 2 3 2\n3 1 2 3\n";
  expect_error(write_text("fuzz_found.off", fuzz_found), "face 1 of 4 is not a line of a count n >= 3 and n vertex numbers (line 8)");
  const std::string vertices = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n";
  expect_error(write_text("count_past_the_line.off", vertices + "4000000000 0 1 2\n"), "face 0 of 1 is not a line");
  expect_error(write_text("two_corners.off", vertices + "2 0 1\n"), "face 0 of 1 is not a line");
  expect_error(write_text("trailing_words.off", vertices + "3 0 1 2 7\n"), "face 0 of 1 is not a line");
  expect_error(write_text("ends_early.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), "face 1 of 2 is not a line");
  expect_error(write_text("short_vertex.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n"), "vertex 1 of 3");
  expect_error(write_text("overflow.off", "OFF\n3 1 0\n0 0 0\n1e39 0 0\n0 1 0\n3 0 1 2\n"), "vertex 1 of 3");
  expect_error(write_text("counts.off", "OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), "is not three counts");
  expect_error(write_text("binary.off", "OFF BINARY\n"), "binary OFF is not read");
  // What the grammar keeps: colours after a COFF face, blank lines, CRLF, exponents, normals.
  const TriangleMesh coloured = read_mesh(write_text(
      "coloured.off", "COFF\r\n3 1 0\r\n\r\n0 0 0 255 0 0 255\r\n1e0 0 0 0 255 0 255\r\n0 .5 0 0 0 255 255\r\n"
                      "3 0 1 2 10 20 30 255\r\n"));
  ASSERT_EQ(coloured.vertices.size(), 3u);
  ASSERT_EQ(coloured.faces.size(), 1u);
  EXPECT_FLOAT_EQ(coloured.vertices[2].y(), 0.5f);
  const TriangleMesh normals = read_mesh(write_text(
      "normals.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"));
  EXPECT_EQ(normals.faces.size(), 1u);
}

TEST_F(MeshIoTest, NanVertexInBinaryPlyIsRejected) {
  write_mesh(path("nan.ply"), testing::make_cube());
  std::fstream f(path("nan.ply"), std::ios::in | std::ios::out | std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t body = text.find("end_header\n");
  ASSERT_NE(body, std::string::npos);
  const float nan = std::nanf("");
  f.seekp(static_cast<std::streamoff>(body + 11 + 4));  // y of vertex 0
  f.write(reinterpret_cast<const char*>(&nan), sizeof nan);
  f.close();
  expect_error(path("nan.ply"), "vertex 0 is not finite");
}

TEST_F(MeshIoTest, WriterRejectsBadIndicesAndFormats) {
  TriangleMesh m = testing::make_cube();
  EXPECT_THROW(write_mesh(path("m.stl"), m), Error);
  m.faces.emplace_back(0, 1, 8);
  EXPECT_THROW(write_mesh(path("m.obj"), m), Error);
  EXPECT_FALSE(fs::exists(path("m.obj")));
}

TEST_F(MeshIoTest, WritesNonManifoldMeshesWithoutLosingTriangles) {
  // Three triangles on one edge: OpenMesh's half-edges cannot hold this directly.
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  write_mesh(path("fan.obj"), m);
  const TriangleMesh back = read_mesh(path("fan.obj"));
  EXPECT_EQ(back.faces.size(), 3u);
}

TEST_F(MeshIoTest, NormalizeCentresTheBoxAndScalesTheLongestEdgeToOne) {
  TriangleMesh m = testing::make_cube(0.5f);
  for (Eigen::Vector3f& v : m.vertices) v = Eigen::Vector3f(4 * v.x() + 3, v.y() - 1, 2 * v.z());
  const TriangleMesh original = m;
  const Normalization n = normalize_mesh(m);
  EXPECT_LT((n.loc - Eigen::Vector3f(3, -1, 0)).norm(), 1e-6f);
  EXPECT_FLOAT_EQ(n.scale, 4.0f);
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& v : m.vertices) box.extend(v);
  EXPECT_LT(box.center().norm(), 1e-6f);
  EXPECT_FLOAT_EQ(box.sizes().maxCoeff(), 1.0f);
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    EXPECT_LT((m.vertices[i] * n.scale + n.loc - original.vertices[i]).norm(), 1e-5f);
  TriangleMesh point;
  point.vertices = {{1, 1, 1}};
  EXPECT_THROW(normalize_mesh(point), Error);
}

}  // namespace rayonet
