#include "feri/wrinkle/model_file.h"

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "render/fnv1a.h"
#include "render/json_numbers.h"

namespace feri {
namespace {

using nlohmann::json;

constexpr char kMagic[8] = {'F', 'E', 'R', 'I', 'M', 'D', 'L', '\n'};

template <class T>
void put(std::string& s, const T& v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
void put_array(std::string& s, const T* p, size_t n) {
  s.append(reinterpret_cast<const char*>(p), n * sizeof(T));
}

struct Cursor {
  std::string_view b;
  size_t pos = 0;
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw ModelError(name + ": " + what); }
  void need(size_t n, const char* what) const {
    if (b.size() - pos < n) fail(std::string("truncated model file (") + what + " ends past the end of the file)");
  }
  template <class T>
  T get(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  // Before anything is allocated for a count read from the header: a header that declares
  // more than the data holds is a truncated file, not an allocation of its size.
  void fits(size_t n, size_t each, const char* what) const {
    if (n > (b.size() - pos) / each) fail(std::string("truncated model file (") + what + ")");
  }
  template <class T>
  void get_array(T* p, size_t n, const char* what) {
    fits(n, sizeof(T), what);
    if (n == 0) return;  // p may be null (an empty vector's data()), which memcpy must not get
    std::memcpy(p, b.data() + pos, n * sizeof(T));
    pos += n * sizeof(T);
  }
};

// The sizes the header declares for the data section.
struct Sizes {
  size_t vertices = 0, triangles = 0, pixels = 0;
  int components = 0, dims = 0;
  Eigen::Index support_vectors = 0;
};

WrinkleModelInfo read_training(const json& t, const Cursor& c) {
  WrinkleModelInfo i;
  i.source = t.at("source");
  i.first_frame = t.at("first_frame");
  i.end_frame = t.at("end_frame");
  i.reference_frame = t.at("reference_frame");
  i.frames = t.at("frames");
  i.components = t.at("components");
  i.explained = t.at("explained_variance");
  i.cv_rmse = t.at("cv_rmse");
  i.cv_relative = t.at("cv_relative");
  i.pca_rmse_feri = t.at("pca_rmse_feri");
  i.pca_rmse_eri = t.at("pca_rmse_eri");
  i.alignment = t.value("alignment", "none");  // files written before the curve alignment
  if (i.alignment != "curves" && i.alignment != "none" && i.alignment != "render") c.fail("unknown FERI alignment '" + i.alignment + "'");
  i.extraction = t.value("extraction", 1);  // files written before the field
  i.seconds = t.at("seconds");
  i.created = t.at("created");
  return i;
}

// The data section (mesh, triangles, pixels, PCA, SVR) in the order serialise_model writes it.
void read_data(Cursor& d, const Sizes& n, const json& comps, WrinkleModel& m) {
  d.fits(n.vertices, 2 * sizeof(float), "mesh");
  m.mesh.resize(n.vertices);
  for (cv::Point2f& p : m.mesh) {
    p.x = d.get<float>("mesh");
    p.y = d.get<float>("mesh");
  }
  d.fits(n.triangles, sizeof(render::Tri), "triangles");
  m.triangles.resize(n.triangles);
  for (render::Tri& tr : m.triangles) {
    d.get_array(tr.data(), 3, "triangles");
    for (int v : tr)
      if (v < 0 || size_t(v) >= n.vertices) d.fail("a triangle's vertex index is out of range");
  }
  d.fits(n.pixels, sizeof(int), "pixels");
  m.pixels.resize(n.pixels);
  d.get_array(m.pixels.data(), n.pixels, "pixels");
  for (int p : m.pixels)
    if (p < 0 || p >= m.canonical.area()) d.fail("a pixel index is out of range");
  d.fits(n.pixels, sizeof(float), "mean FERI");
  m.mean.resize(Eigen::Index(n.pixels));
  d.get_array(m.mean.data(), n.pixels, "mean FERI");
  d.fits(n.pixels * size_t(n.components), sizeof(float), "eigen FERIs");
  m.basis.resize(Eigen::Index(n.pixels), n.components);
  d.get_array(m.basis.data(), n.pixels * size_t(n.components), "eigen FERIs");
  m.variances.resize(n.components);
  d.get_array(m.variances.data(), size_t(n.components), "variances");
  m.svr.dims = n.dims;
  d.fits(size_t(n.support_vectors), size_t(n.dims) * sizeof(float), "support vectors");
  m.svr.sv.resize(n.support_vectors, n.dims);
  d.get_array(m.svr.sv.data(), size_t(n.support_vectors) * size_t(n.dims), "support vectors");
  for (const json& cj : comps) {
    SvrComponent s;
    s.params = {cj.at("C"), cj.at("gamma"), cj.at("epsilon")};
    s.rho = cj.at("rho");
    s.y_mean = cj.at("y_mean");
    s.y_std = cj.at("y_std");
    s.cv_rmse = cj.at("cv_rmse");
    s.train_rmse = cj.at("train_rmse");
    const size_t ns = cj.at("support");
    if (ns > size_t(n.support_vectors)) d.fail("an SVR has more support vectors than the file holds");
    d.fits(ns, sizeof(int) + sizeof(float), "SVR support");
    s.sv.resize(ns);
    s.alpha.resize(ns);
    d.get_array(s.sv.data(), ns, "SVR support indices");
    d.get_array(s.alpha.data(), ns, "SVR coefficients");
    for (int v : s.sv)
      if (v < 0 || v >= n.support_vectors) d.fail("an SVR support index is out of range");
    m.svr.components.push_back(std::move(s));
  }
}

}  // namespace

uint64_t model_checksum(std::string_view bytes) { return render::fnv1a64(bytes); }

std::string serialise_model(const WrinkleModel& m) {
  const int k = m.components();
  json h;
  h["format"] = "feri-model";
  h["version"] = kWrinkleModelVersion;
  h["canonical"] = {m.canonical.width, m.canonical.height};
  h["vertices"] = m.mesh.size();
  h["triangles"] = m.triangles.size();
  h["pixels"] = m.pixels.size();
  h["components"] = k;
  h["support_vectors"] = m.svr.sv.rows();
  h["fap_dims"] = m.svr.dims;
  h["fap_mean"] = std::vector<float>(m.norm.mean.begin(), m.norm.mean.end());
  h["fap_inv_std"] = std::vector<float>(m.norm.inv_std.begin(), m.norm.inv_std.end());
  json comps = json::array();
  for (const SvrComponent& c : m.svr.components)
    comps.push_back({{"C", c.params.C}, {"gamma", c.params.gamma}, {"epsilon", c.params.epsilon}, {"rho", c.rho},
                     {"y_mean", c.y_mean}, {"y_std", c.y_std}, {"support", c.sv.size()}, {"cv_rmse", c.cv_rmse},
                     {"train_rmse", c.train_rmse}});
  h["svr"] = comps;
  const WrinkleModelInfo& i = m.info;
  h["training"] = {{"source", i.source}, {"first_frame", i.first_frame}, {"end_frame", i.end_frame},
                   {"reference_frame", i.reference_frame}, {"frames", i.frames}, {"components", i.components},
                   {"explained_variance", i.explained}, {"cv_rmse", i.cv_rmse}, {"cv_relative", i.cv_relative},
                   {"pca_rmse_feri", i.pca_rmse_feri}, {"pca_rmse_eri", i.pca_rmse_eri}, {"alignment", i.alignment}, {"extraction", i.extraction}, {"seconds", i.seconds},
                   {"created", i.created}};
  const std::string header = h.dump();

  std::string blob;
  for (const cv::Point2f& p : m.mesh) {
    put(blob, p.x);
    put(blob, p.y);
  }
  for (const render::Tri& t : m.triangles) put_array(blob, t.data(), 3);
  put_array(blob, m.pixels.data(), m.pixels.size());
  put_array(blob, m.mean.data(), size_t(m.mean.size()));
  put_array(blob, m.basis.data(), size_t(m.basis.size()));  // column-major
  put_array(blob, m.variances.data(), size_t(m.variances.size()));
  put_array(blob, m.svr.sv.data(), size_t(m.svr.sv.size()));  // row-major
  for (const SvrComponent& c : m.svr.components) {
    put_array(blob, c.sv.data(), c.sv.size());
    put_array(blob, c.alpha.data(), c.alpha.size());
  }

  std::string out(kMagic, sizeof kMagic);
  put(out, uint32_t(kWrinkleModelVersion));
  put(out, uint64_t(header.size()));
  out += header;
  put(out, uint64_t(blob.size()));
  out += blob;
  put(out, model_checksum(out));
  return out;
}

WrinkleModel parse_model(std::string_view b, const std::string& name) {
  Cursor c{b, 0, name};
  if (b.size() < sizeof kMagic || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0)
    c.fail("not a feri wrinkle model (wrong magic; expected a file written by `feri train`)");
  c.pos = sizeof kMagic;
  const uint32_t version = c.get<uint32_t>("version");
  if (version != uint32_t(kWrinkleModelVersion))
    c.fail("model file version " + std::to_string(version) + " is not supported (this feri reads version " +
           std::to_string(kWrinkleModelVersion) + ")");
  const uint64_t hl = c.get<uint64_t>("header length");
  c.need(hl, "header");
  const std::string_view htext = b.substr(c.pos, hl);
  c.pos += hl;
  const uint64_t bl = c.get<uint64_t>("data length");
  c.need(bl, "data");
  const size_t blob_start = c.pos;
  c.pos += bl;
  const uint64_t sum = c.get<uint64_t>("checksum");
  if (c.pos != b.size()) c.fail(std::to_string(b.size() - c.pos) + " unexpected bytes after the checksum");
  if (sum != model_checksum(b.substr(0, c.pos - sizeof sum))) c.fail("corrupted model file (checksum mismatch)");

  WrinkleModel m;
  try {
    const json h = json::parse(htext);
    if (const auto x = render::json_float_out_of_range(h)) c.fail("header: " + render::number_out_of_range(*x));
    if (h.at("format") != "feri-model") c.fail("header format is not feri-model");
    m.canonical = {h.at("canonical").at(0).get<int>(), h.at("canonical").at(1).get<int>()};
    Sizes n;
    n.vertices = h.at("vertices"), n.triangles = h.at("triangles"), n.pixels = h.at("pixels");
    n.components = h.at("components"), n.dims = h.at("fap_dims");
    n.support_vectors = h.at("support_vectors").get<Eigen::Index>();
    if (m.canonical.width < 2 || m.canonical.height < 2 || m.canonical.area() > (1 << 24) || n.components < 1 ||
        n.components > 4096 || n.dims != kFapDims || n.pixels > size_t(m.canonical.area()) || n.support_vectors < 0)
      c.fail("inconsistent sizes in the header");
    const auto mean = h.at("fap_mean").get<std::vector<float>>(), inv = h.at("fap_inv_std").get<std::vector<float>>();
    if (mean.size() != size_t(kFapDims) || inv.size() != size_t(kFapDims)) c.fail("FAP normalisation must have 68 entries");
    std::copy(mean.begin(), mean.end(), m.norm.mean.begin());
    std::copy(inv.begin(), inv.end(), m.norm.inv_std.begin());
    const json& comps = h.at("svr");
    if (!comps.is_array() || comps.size() != size_t(n.components)) c.fail("the SVR list does not have one model per component");
    m.info = read_training(h.at("training"), c);
    Cursor d{b.substr(0, blob_start + bl), blob_start, name};
    read_data(d, n, comps, m);
    if (d.pos != blob_start + bl) c.fail("the data section's length does not match the header");
  } catch (const nlohmann::json::exception& e) {
    c.fail(std::string("bad model header: ") + e.what());
  }
  return m;
}

WrinkleModel load_model(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ModelError(path.string() + ": cannot open the wrinkle model");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_model(ss.str(), path.string());
}

}  // namespace feri
