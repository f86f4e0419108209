#pragma once

#include <string>

namespace arcfilter
{
  /** \brief Write \a text to \a path through a temporary file renamed into place, so the file
    * is either the old one or the complete new one. \throws std::runtime_error "PATH: problem".
    */
  void writeTextFileAtomic (const std::string &path, const std::string &text);
}
