# The include paths of arcfilter 0.1, before the headers were grouped by stage like PCL's modules
# (<arcfilter/ror.h> is now <arcfilter/filters/ror.h>). Each old path is a forwarding header,
# generated into the build tree and installed, that says where the header went. They are removed
# in arcfilter 0.3; define ARCFILTER_NO_DEPRECATED_INCLUDE_WARNING to silence the notice meanwhile.
set(ARCFILTER_DEPRECATED_HEADERS
  dror.h filters/dror.h
  dsor.h filters/dsor.h
  lior.h filters/lior.h
  ror.h filters/ror.h
  range_aware_temporal_filter.h filters/range_aware_temporal_filter.h
  temporal_probabilistic_radius_filter.h filters/temporal_probabilistic_radius_filter.h
  scan_buffer.h filters/scan_buffer.h
  voxel_grid_index.h filters/voxel_grid_index.h
  filter_factory.h filters/filter_factory.h
  impl/dror.hpp filters/impl/dror.hpp
  impl/dsor.hpp filters/impl/dsor.hpp
  impl/lior.hpp filters/impl/lior.hpp
  impl/ror.hpp filters/impl/ror.hpp
  impl/range_aware_temporal_filter.hpp filters/impl/range_aware_temporal_filter.hpp
  impl/temporal_probabilistic_radius_filter.hpp filters/impl/temporal_probabilistic_radius_filter.hpp
  impl/radius_count.hpp filters/impl/radius_count.hpp
  atomic_file.h io/atomic_file.h
  pcd_parser.h io/pcd_parser.h
  pcd_sequence_writer.h io/pcd_sequence_writer.h
  pose_file.h io/pose_file.h
  sequence_reader.h io/sequence_reader.h
  scan_prefetcher.h io/scan_prefetcher.h
  octomap_batch_sink.h map/octomap_batch_sink.h
  octomap_io.h map/octomap_io.h
  evaluation.h evaluation/evaluation.h
  pipeline.h pipeline/pipeline.h
  run_metrics.h pipeline/run_metrics.h
  stage_timer.h pipeline/stage_timer.h
)

function(arcfilter_generate_deprecated_headers out_dir)
  list(LENGTH ARCFILTER_DEPRECATED_HEADERS n)
  math(EXPR last "${n} - 1")
  foreach(i RANGE 0 ${last} 2)
    math(EXPR j "${i} + 1")
    list(GET ARCFILTER_DEPRECATED_HEADERS ${i} old)
    list(GET ARCFILTER_DEPRECATED_HEADERS ${j} new)
    file(CONFIGURE OUTPUT ${out_dir}/arcfilter/${old} CONTENT
"// Deprecated include path: use <arcfilter/${new}>. Removed in arcfilter 0.3.
#pragma once
#ifndef ARCFILTER_NO_DEPRECATED_INCLUDE_WARNING
#pragma message(\"<arcfilter/${old}> is deprecated: include <arcfilter/${new}>\")
#endif
#include <arcfilter/${new}>
" @ONLY)
  endforeach()
endfunction()
