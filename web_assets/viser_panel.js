"use strict";
// Loaded into viser's page (served by the studio at /viser/): hides the parts of viser's panel meant
// for developers: the websocket address field and the "Dev Settings" switch. viser 1.1.1 has no
// option for it, so this watches the panel as viser builds it.
(function () {
  function tidy() {
    document.querySelectorAll("input.mantine-TextInput-input").forEach((input) => {
      if (/^wss?:\/\//.test(input.value)) {
        const root = input.closest(".mantine-TextInput-root") || input.parentElement;
        if (root) { root.style.display = "none"; }
      }
    });
    document.querySelectorAll(".mantine-Checkbox-root").forEach((box) => {
      if (box.textContent.trim() === "Dev Settings") { box.style.display = "none"; }
    });
  }
  new MutationObserver(tidy).observe(document.documentElement, { childList: true, subtree: true });
  document.addEventListener("DOMContentLoaded", tidy);
})();
