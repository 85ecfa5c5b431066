// PCD files written through the checked writer (pipeline/core/file_io.h). PCL's own
// savePCDFileBinary maps the file into memory and copies the points into the mapping: on a
// full disk that is a SIGBUS, or a file cut short with a success returned. The header comes from
// PCL (PCDWriter::generateHeader) and the data is laid out as PCL lays it out (each field of
// each point packed, padding left out), so the bytes are the same as PCL's; the write is one
// checked write that fails with IoError naming the path and the errno.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <filesystem>
#include <string>

namespace pb {

// The bytes of a binary PCD file of `cloud`, as pcl::io::savePCDFileBinary writes them.
std::string PcdBinaryBytes(const pcl::PointCloud<pcl::PointXYZRGB>& cloud);

// Writes them to `file`. Throws IoError naming the path and the errno.
void WritePcdBinary(const std::filesystem::path& file, const pcl::PointCloud<pcl::PointXYZRGB>& cloud);

}  // namespace pb
