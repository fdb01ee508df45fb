#pragma once
// Helpers shared by the sequence reader and writer; private to the datasets part.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ferroclimb/datasets/sequence.h"

namespace ferroclimb {

/// ".pcd", ".png", … in lower case.
std::string lowerExtension(const std::string& path);
/// Throws InputError "PATH: no such file" (or "is a folder") unless path is a regular file.
void requireRegularFile(const std::string& path);
/// A 16-bit single-channel image; InputError if unreadable or of another type.
cv::Mat readDepthImage(const std::string& path);

/// truth/planes.yaml.
std::vector<TruthFace> readTruthFaces(const std::string& path);
void writeTruthFaces(const std::string& path, const std::vector<TruthFace>& faces);

/// The shortest decimal text that reads back as exactly `value` ("0.17", not
/// "0.17000000000000001").
std::string formatDouble(double value);

/// Frame file name inside frames/ or truth/labels/: 000042.pcd.
std::string frameFileName(size_t index, const std::string& extension);

}  // namespace ferroclimb
