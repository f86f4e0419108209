#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <arcfilter/render/render_error.h>
#include <arcfilter/io/sequence_reader.h>  // arcfilter::InputError
#include <arcfilter/render/scene.h>
#include <arcfilter/render/snapshot_options.h>

namespace arcfilter
{
  namespace render
  {
    /** \brief What a snapshot wrote and showed. */
    struct SnapshotResult
    {
      std::vector<std::string> files;          ///< PNG files written
      std::vector<std::size_t> points;         ///< per panel: finite points (exact)
      std::vector<std::size_t> arc_points;     ///< per panel: points with label LABEL_ARC
      std::vector<std::size_t> voxels;         ///< per panel: occupied voxels
      ColorMode color = ColorMode::Auto;       ///< the colouring used (Auto resolved)
      std::string xvfb_display;                ///< the private Xvfb used, or "" (existing DISPLAY)
      std::vector<std::string> warnings;       ///< e.g. "no intensity field: colouring by height"
    };

    /** \brief Render one panel (the accumulated \a inputs, see loadScene()) to \a png_path.
      *
      * Off screen; starts and stops a private Xvfb (XvfbGuard) when there is no DISPLAY.
      * The PNG is written through a temporary file renamed into place.
      * \throws arcfilter::InputError for a bad input, RenderError for anything else.
      */
    SnapshotResult renderSnapshot (const std::vector<std::string> &inputs,
                                   const std::string &png_path,
                                   const SnapshotOptions &options = {});

    /** \brief Render "before" (\a raw_inputs) and "after" (\a filtered_inputs) side by side in
      * one PNG (or two files with options.separate_files), both with the same camera and framing.
      *
      * This is what `pcd_filter --snapshot FILE.png` calls: raw_inputs are pcd_filter's inputs,
      * filtered_inputs its --output-dir (same file names, same VIEWPOINTs), or its --map.
      * Each panel is one or more inputs as in loadScene(). In label colouring, arcs (label 1)
      * are red and real structure grey; points of the before panel that the filter removed are
      * marked (matched by world coordinates): red when the file has no label field (the filter
      * judged them arcs), orange for labelled real structure that was removed. The after panel
      * shows only the kept points, so its red is the arcs the filter missed.
      * Starts and stops a private Xvfb when there is no DISPLAY.
      * \throws arcfilter::InputError for a bad input, RenderError for anything else.
      */
    SnapshotResult renderBeforeAfter (const std::vector<std::string> &raw_inputs,
                                      const std::vector<std::string> &filtered_inputs,
                                      const std::string &png_path,
                                      const SnapshotOptions &options = {});

    /** \brief Render one or two already loaded scenes (two: before, after) to \a png_path.
      * \throws RenderError (also for an empty \a scenes or more than two).
      */
    SnapshotResult renderScenes (const std::vector<Scene> &scenes, const std::string &png_path,
                                 const SnapshotOptions &options = {});
  }
}
