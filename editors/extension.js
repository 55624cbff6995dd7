// The DCA extension for VS Code: starts `dca lsp` (stdio) for .dca files.
// Highlighting needs nothing of this file: package.json contributes the TextMate grammar.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("dca");
  const [command, ...args] = config.get("server.command", ["dca", "lsp"]);
  client = new LanguageClient(
    "dca",
    "DCA language server",
    { command, args },
    {
      documentSelector: [{ scheme: "file", language: "dca" }],
      initializationOptions: { maxStates: config.get("server.maxStates", 1000000) },
    },
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
