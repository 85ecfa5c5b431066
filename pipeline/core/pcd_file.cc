#include "pipeline/core/pcd_file.h"

#include <pcl/io/pcd_io.h>

#include <cstring>

#include "pipeline/core/file_io.h"

namespace pb {

std::string PcdBinaryBytes(const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  using Point = pcl::PointXYZRGB;
  std::string out = pcl::PCDWriter::generateHeader<Point>(cloud) + "DATA binary\n";
  const auto fields = pcl::getFields<Point>();
  std::size_t point_bytes = 0;
  for (const auto& f : fields)
    if (f.name != "_") point_bytes += pcl::getFieldSize(f.datatype) * f.count;
  const std::size_t header = out.size();
  out.resize(header + point_bytes * cloud.size());
  char* p = out.data() + header;
  for (const Point& point : cloud.points)
    for (const auto& f : fields) {
      if (f.name == "_") continue;
      const std::size_t n = pcl::getFieldSize(f.datatype) * f.count;
      std::memcpy(p, reinterpret_cast<const char*>(&point) + f.offset, n);
      p += n;
    }
  return out;
}

void WritePcdBinary(const std::filesystem::path& file, const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  WriteFile(file, PcdBinaryBytes(cloud));
}

}  // namespace pb
