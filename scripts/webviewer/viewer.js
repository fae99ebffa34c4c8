// millbot's web viewer page: mounts the App of @foxglove/studio-base (its UMD bundle puts its exports on window)
// with an in-memory settings store and an in-memory layout storage holding one layout, the served layout.json.
// Open http://127.0.0.1:PORT/?layoutId=millbot&ds=remote-file&ds.url=http://127.0.0.1:PORT/bag.mcap
"use strict";

class MemoryAppConfiguration {
  constructor(values) {
    this.values = new Map(Object.entries(values));
    this.listeners = new Map();
  }
  get(key) {
    return this.values.get(key);
  }
  async set(key, value) {
    this.values.set(key, value);
    for (const cb of this.listeners.get(key) ?? []) {
      cb(value);
    }
  }
  addChangeListener(key, cb) {
    if (!this.listeners.has(key)) {
      this.listeners.set(key, new Set());
    }
    this.listeners.get(key).add(cb);
  }
  removeChangeListener(key, cb) {
    this.listeners.get(key)?.delete(cb);
  }
}

// ILayoutStorage: every namespace sees the same layouts; edits made in the page live until it is closed
class MemoryLayoutStorage {
  constructor(layouts) {
    this.layouts = new Map(layouts.map((layout) => [layout.id, layout]));
  }
  async list(_namespace) {
    return Array.from(this.layouts.values());
  }
  async get(_namespace, id) {
    return this.layouts.get(id);
  }
  async put(_namespace, layout) {
    this.layouts.set(layout.id, layout);
    return layout;
  }
  async delete(_namespace, id) {
    this.layouts.delete(id);
  }
  async importLayouts(_params) {}
}

async function main() {
  const studio = window;
  const response = await fetch("layout.json");
  if (!response.ok) {
    throw new Error(`layout.json: HTTP ${response.status}`);
  }
  const data = await response.json();
  const now = new Date().toISOString();
  const layout = {
    id: "millbot",
    name: "millbot",
    permission: "CREATOR_WRITE",
    baseline: { data, savedAt: now },
    working: undefined,
    syncInfo: undefined,
  };
  const settings = {
    colorScheme: "dark",
    timezone: "UTC",
    "telemetry.telemetryEnabled": false,
    "telemetry.crashReportingEnabled": false,
    "updates.enabled": false,
    hideSignInPrompt: true,
    launchPreference: "web",
    "ui.open-dialog-startup": false,
  };
  await studio.initI18n();
  const app = React.createElement(studio.App, {
    deepLinks: [window.location.href],
    appConfiguration: new MemoryAppConfiguration(settings),
    layoutStorage: new MemoryLayoutStorage([layout]),
    dataSources: [new studio.RemoteDataSourceFactory(), new studio.McapLocalDataSourceFactory()],
    extensionLoaders: [],
    enableLaunchPreferenceScreen: false,
    enableGlobalCss: true,
  });
  ReactDOM.render(app, document.getElementById("root"));
}

main().catch((error) => {
  console.error("millbot viewer:", error);
  document.getElementById("root").textContent = `millbot viewer failed: ${error}`;
});
