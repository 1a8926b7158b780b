/* portdock book: click a figure to see it at full size; a note where a live widget would be.
 *
 * Figures are drawn wider than the text column and shrunk to fit it. Clicking one opens
 * it at its own pixel size in an overlay (scroll to pan; click, Esc or the close button
 * to leave). Interactive widgets need a running Jupyter kernel, which the rendered book
 * does not have: each one gets a short note saying so (the chapters show a static
 * version of what the widget draws). No file is loaded from the network.
 */
(function () {
  "use strict";

  var overlay = null;

  function closeOverlay() {
    if (overlay) {
      overlay.remove();
      overlay = null;
      document.body.classList.remove("pd-zoom-open");
    }
  }

  function openOverlay(img) {
    closeOverlay();
    overlay = document.createElement("div");
    overlay.className = "pd-zoom-overlay";
    overlay.setAttribute("role", "dialog");
    overlay.setAttribute("aria-modal", "true");
    overlay.setAttribute("aria-label", "Figure at full size (click or press Esc to close)");
    var close = document.createElement("button");
    close.className = "pd-zoom-close";
    close.type = "button";
    close.setAttribute("aria-label", "Close the full-size figure");
    close.textContent = "\u00d7";
    var big = document.createElement("img");
    big.className = "pd-zoom-image";
    big.src = img.currentSrc || img.src;
    big.alt = img.alt || "";
    overlay.appendChild(close);
    overlay.appendChild(big);
    overlay.addEventListener("click", closeOverlay);
    document.body.appendChild(overlay);
    document.body.classList.add("pd-zoom-open");
    close.focus();
  }

  function zoomable(img) {
    // figures in the page's body: cell outputs and figure directives, not links, logos
    // or the frames of a JavaScript animation (those have their own controls)
    if (img.closest("a, .animation, .pd-zoom-overlay, .navbar-brand")) return false;
    return Boolean(img.closest(".cell_output, figure, .figure, .bd-article"));
  }

  function markFigures() {
    var images = document.querySelectorAll(".bd-article img, article img, main img");
    images.forEach(function (img) {
      if (!zoomable(img) || img.classList.contains("pd-zoomable")) return;
      img.classList.add("pd-zoomable");
      img.setAttribute("tabindex", "0");
      img.setAttribute("title", "Click to enlarge");
      img.addEventListener("click", function (event) {
        event.preventDefault();
        openOverlay(img);
      });
      img.addEventListener("keydown", function (event) {
        if (event.key === "Enter" || event.key === " ") {
          event.preventDefault();
          openOverlay(img);
        }
      });
    });
  }

  function noteWidgets() {
    var views = document.querySelectorAll(
      'script[type="application/vnd.jupyter.widget-view+json"]');
    views.forEach(function (view) {
      var next = view.nextElementSibling;
      if (next && next.classList.contains("pd-widget-note")) return;
      var note = document.createElement("p");
      note.className = "pd-widget-note";
      note.textContent = "Interactive widget: it needs a live Jupyter kernel. Open this " +
        "chapter's notebook in Jupyter to use it; the page shows a static version.";
      view.parentNode.insertBefore(note, view.nextSibling);
    });
  }

  document.addEventListener("keydown", function (event) {
    if (event.key === "Escape") closeOverlay();
  });

  function init() {
    markFigures();
    noteWidgets();
  }

  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", init);
  } else {
    init();
  }
})();
