#include "rehab/core/error.hpp"

#include <cerrno>
#include <cstring>

namespace rehab {

std::string plain_errno_reason(int err) {
  switch (err) {
    case ENOENT:
      return "does not exist";
    case EACCES:
    case EPERM:
      return "permission denied";
    case ELOOP:
      return "too many levels of symbolic links (a symlink loop?)";
    case ENAMETOOLONG:
      return "the path is too long";
    case ENOTDIR:
      return "a part of the path is a file, not a folder";
    case EISDIR:
      return "is a folder, not a file";
    case EROFS:
      return "the file system is read-only";
    case ENOSPC:
      return "no space left on the device";
    case EEXIST:
      return "already exists";
    default:
      return std::strerror(err);
  }
}

}  // namespace rehab
