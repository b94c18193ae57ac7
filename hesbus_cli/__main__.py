from hesbus_cli.cli.app import main

main()
